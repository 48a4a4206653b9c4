"""The progress a background analysis reports: stages in words, never optimiser internals."""

from __future__ import annotations

from backend.services.analysis_jobs import _progress


class _Ctx:
    def __init__(self) -> None:
        self.reports: list[tuple[float, str]] = []

    def progress(self, fraction: float, message: str) -> None:
        self.reports.append((fraction, message))


def test_progress_names_the_stage_and_hides_the_optimiser() -> None:
    ctx = _Ctx()
    report = _progress(ctx)  # type: ignore[arg-type]
    for line in (
        "identifying a quarter-car model from the recording",
        "identification: iteration 3, cost 51.2",
        "separating suspension friction from damping",
        "friction fit: iteration 2, cost 118.1",
    ):
        report(line)
    messages = [m for _, m in ctx.reports]
    assert messages == [
        "Identifying a model of the car from the recording",
        "Identifying a model of the car from the recording",
        "Separating suspension friction from damping",
        "Separating suspension friction from damping",
    ]
    fractions = [f for f, _ in ctx.reports]
    assert fractions == sorted(fractions) and all(0 < f < 1 for f in fractions)
