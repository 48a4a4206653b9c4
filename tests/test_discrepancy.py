"""The discrepancy workflow's parts: features and noise, fits, localisation, model file, CLI.

Reference values are the simulations' own parameters (damper scale, friction, masses)
or the measured curves themselves; the proof over hidden effects is in
tests/test_discrepancy_proof.py.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from backend.cli.main import app as cli
from backend.diagnostics.discrepancy.candidates import CANDIDATE_BY_NAME, Structure
from backend.diagnostics.discrepancy.estimator import JointFit, RunData
from backend.diagnostics.discrepancy.features import FEATURES, measured_features
from backend.diagnostics.discrepancy.model_file import (
    ModelFileError,
    enlarged_vehicle,
    free_name,
    save_vehicle,
)
from backend.diagnostics.discrepancy.where import localise
from backend.diagnostics.discrepancy.workflow import base_structure, run_discrepancy
from backend.diagnostics.prepared import PreparedRecording, prepare
from backend.diagnostics.replay_fit import forward_jacobian
from models.effects import ALL_EFFECTS, Effect
from models.quarter_car import QuarterCar, effects_for
from models.recording import Recording, write_recording
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import PACKAGE_DATA_DIR, ModelLibrary, VehicleModel, load_vehicle

MODELS_DIR_ENV = "SHOCKLAB_MODELS_DIR"

ASTRA, AGILA = "opel-astra-van-rear", "opel-agila-rear"
CLI_KEYS = {
    "base",
    "where",
    "gap_before",
    "steps",
    "named_effects",
    "gap_after",
    "gap_reduction_pct",
    "saved_model",
}


def _vehicle(name: str) -> VehicleModel:
    v = load_vehicle(name)
    assert isinstance(v, VehicleModel)
    return v


@cache
def recording(
    vehicle: str,
    scale: float,
    seed: int,
    effects: frozenset[Effect] = ALL_EFFECTS,
    ats1_n: float | None = None,
) -> Recording:
    """A noisy simulated standard test (cached: several tests share recordings)."""
    qc = QuarterCar.from_vehicle(_vehicle(vehicle), scale, effects, ats1_n=ats1_n)
    return simulate_standard_test(qc, SensorOptions(seed=seed))[0]


def prepared(vehicle: str, scale: float, seed: int, **kw: object) -> PreparedRecording:
    return prepare(recording(vehicle, scale, seed, **kw))  # type: ignore[arg-type]


def test_the_measured_curves_have_zero_residual_against_themselves() -> None:
    prep = prepared(ASTRA, 0.3, 1)
    t = measured_features(prep)
    r = t.residuals(prep.curves)
    assert r.size == max(s.stop for s in t.blocks.values())
    np.testing.assert_allclose(r, 0.0, atol=1e-9)
    assert set(t.blocks) == {f.name for f in FEATURES}


@pytest.mark.parametrize(("vehicle", "scale"), [(ASTRA, 0.12), (AGILA, 0.3), (ASTRA, 0.8)])
def test_the_true_model_fits_to_the_noise_level(vehicle: str, scale: float) -> None:
    data = RunData.from_prepared([prepared(vehicle, scale, 2)])
    fit = JointFit(Structure(_vehicle(vehicle), ALL_EFFECTS)).fit(data)
    # The damper scale the recording was simulated with, found without being told.
    assert abs(fit.damper_scales_[0] - scale) < 0.02 * scale
    assert 0.3 < fit.variance_ < 1.5
    assert fit.gap() < 0.5
    assert localise(data.targets, fit.predict(data)) == []


def test_a_parameter_that_leaves_a_recording_unchanged_costs_it_no_simulation() -> None:
    data = RunData.from_prepared([prepared(AGILA, 0.3, 3), prepared(AGILA, 0.5, 4)])
    est = JointFit(Structure(_vehicle(AGILA), ALL_EFFECTS))
    x = np.array([0.3, 0.5])
    before = [m.n_evaluations for m in data.models]
    forward_jacobian(data.models, lambda v: est.cars(data, v), x, np.full(2, 0.01), x + 1, [0])
    after = [m.n_evaluations for m in data.models]
    # The first recording's scale: the base point and the shifted one for it, none for the
    # second recording beyond its base point.
    assert after[0] - before[0] == 2 and after[1] - before[1] == 1


def test_effects_already_in_the_base_are_offered_only_to_be_refitted() -> None:
    v = _vehicle(ASTRA)
    full = Structure(v, effects_for("nonlinear"))
    offered = {c.name: c.kind for c in full.remaining()}
    # Every structural effect is on: only friction comes back, with Ats1 free (a refit);
    # besides it the parametric and the sensor candidates.
    assert offered == {
        "sliding_friction": "parametric",
        "tyre_stiffness": "parametric",
        "unsprung_mass": "parametric",
        "sprung_mass": "parametric",
        "plate_mass": "parametric",
        "channel_delay": "sensor",
        "mains_interference": "sensor",
    }
    linear = Structure(v, effects_for("linear"))
    assert len(linear.remaining()) == 11
    plus = linear.with_candidate(CANDIDATE_BY_NAME["sliding_friction"])
    assert Effect.SLIDING_FRICTION in plus.effects
    assert [p.name for p in plus.parameters(14.5)] == ["ats1_n"]
    # The plate's true mass replaces the believed one only when fitted.
    assert plus.car(0.3, {}, 14.5).plate_mass_kg == 14.5
    assert plus.car(0.3, {"m3_kg": 20.0}, 14.5).plate_mass_kg == 20.0
    with pytest.raises(ValueError, match="plate_inertia"):
        base_structure(v, "nonlinear", ["plate_inertia"])


def test_hidden_friction_is_localised_in_words_and_numbers() -> None:
    without = effects_for("nonlinear", frozenset({Effect.SLIDING_FRICTION}))
    res = run_discrepancy(
        [("a", prepared(ASTRA, 0.3, 5))], _vehicle(ASTRA), "nonlinear", ["sliding_friction"]
    )
    assert res.base.effects == sorted(e.value for e in without)
    phi = [w for w in res.where if w.feature == "phi"]
    assert phi, [w.message for w in res.where]
    # Each message states its band and difference; the numbers match the curves.
    w = phi[0]
    assert (
        f"{abs(w.difference):.1f} deg" in w.message
        and f"{w.f_lo_hz:g}-{w.f_hi_hz:g} Hz" in w.message
    )
    c = res.curves["phi"][0]
    f = np.array(c.f_hz)
    band = (f >= w.f_lo_hz) & (f < w.f_hi_hz)
    d = np.array(c.base)[band] - np.array(c.measured)[band]
    assert abs(np.mean(d) - w.difference) < 0.3 * abs(w.difference) + 0.2
    assert res.named_effects == ["sliding_friction"]
    assert res.where_after == []
    # Per feature, before and after, and the three curves on the measured cycles.
    assert {g.feature for g in res.features} == {f.name for f in FEATURES}
    assert len(c.f_hz) == len(c.measured) == len(c.base) == len(c.enlarged)


def test_clean_linear_data_on_the_linear_base_has_nothing_missing() -> None:
    prep = prepared(AGILA, 0.3, 6, effects=effects_for("linear"))
    res = run_discrepancy([("lin", prep)], _vehicle(AGILA), "linear")
    assert res.named_effects == [] and res.verdict == "nothing_missing"
    assert res.saved_model is None and res.saved_model_reason


@pytest.mark.slow
@pytest.mark.parametrize(("vehicle", "scales"), [(ASTRA, (0.26, 0.49)), (AGILA, (0.2, 0.44))])
def test_the_linear_base_on_non_linear_data_names_friction_among_the_effects(
    vehicle: str, scales: tuple[float, ...]
) -> None:
    # The published situation: the linear model against cars with friction (Astra 40 N,
    # Agila 20 N) and the other non-linearities.
    v = _vehicle(vehicle)
    preps = [(f"s{s}", prepared(vehicle, s, 7 + i)) for i, s in enumerate(scales)]
    res = run_discrepancy(preps, v, "linear")
    assert "sliding_friction" in res.named_effects
    assert abs(res.parameters["ats1_n"].value - v.nonlinear.ats1_n) <= 0.2 * v.nonlinear.ats1_n
    assert res.gap_reduction_pct is not None and res.gap_reduction_pct >= 70
    # Friction closes a large part of the gap: without it, most of the gap is back.
    friction = next(c for c in res.contributions if c.effect == "sliding_friction")
    assert friction.gap_without > 0.3 * res.gap_before


def test_the_enlarged_model_file_loads_back_with_the_fitted_values(tmp_path: Path) -> None:
    base = _vehicle(ASTRA)
    params = {"ats1_n": 37.5, "k2_scale": 0.8, "m2_kg": 41.0, "m3_kg": 19.0}
    v = enlarged_vehicle(
        base, "astra-enlarged", params, ["sliding_friction"], ["sha256:ab"], "test"
    )
    path = save_vehicle(v, tmp_path)
    models = ModelLibrary((PACKAGE_DATA_DIR, tmp_path))
    loaded = models.load("astra-enlarged")
    assert isinstance(loaded, VehicleModel) and path.name == "astra-enlarged.toml"
    assert loaded.nonlinear.ats1_n == 37.5
    assert loaded.linear.k2_n_per_m == pytest.approx(0.8 * base.linear.k2_n_per_m)
    assert loaded.nonlinear.cs2_n_per_m == pytest.approx(0.8 * base.nonlinear.cs2_n_per_m)
    assert loaded.linear.m2_kg == 41.0 and loaded.stand.plate_mass_kg == 19.0
    assert loaded.lineage is not None and loaded.lineage.base == ASTRA
    assert loaded.lineage.effects_added == ("sliding_friction",)
    assert loaded.lineage.recordings == ("sha256:ab",)
    with pytest.raises(ModelFileError, match="exists"):
        save_vehicle(v, tmp_path)
    assert free_name("astra-enlarged", models) == "astra-enlarged-2"
    assert free_name(ASTRA, models) == f"{ASTRA}-2"
    shipped = enlarged_vehicle(base, AGILA, params, [], [], "clash")
    with pytest.raises(ModelFileError, match="exists"):
        save_vehicle(shipped, tmp_path)


@pytest.fixture(scope="module")
def recording_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two recordings of the Agila with friction, for a base without it."""
    d = tmp_path_factory.mktemp("discrepancy")
    out = []
    for i, scale in enumerate((0.24, 0.44)):
        path = d / f"agila-{i}.csv"
        write_recording(recording(AGILA, scale, 20 + i), str(path))
        out.append(path)
    return out


def test_cli_prints_the_result_and_saves_the_enlarged_model(
    recording_files: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(MODELS_DIR_ENV, str(tmp_path))
    args = ["discrepancy", "--vehicle", AGILA, "--without", "sliding_friction"]
    res = CliRunner().invoke(
        cli, [*args, "--save-as", "agila-friction", *map(str, recording_files), "--json"]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert set(doc) >= CLI_KEYS
    assert doc["base"]["model"] == "nonlinear" and "sliding_friction" not in doc["base"]["effects"]
    assert doc["named_effects"] == ["sliding_friction"]
    step = doc["steps"][0]
    assert step["effect"] == "sliding_friction" and set(step["params"]) == {"ats1_n"}
    assert step["uncertainty"]["ats1_n"] > 0
    assert doc["saved_model"] == "agila-friction"
    saved = ModelLibrary((PACKAGE_DATA_DIR, tmp_path)).load("agila-friction")
    assert isinstance(saved, VehicleModel)
    assert saved.nonlinear.ats1_n == pytest.approx(doc["parameters"]["ats1_n"]["value"], rel=1e-4)
    assert abs(saved.nonlinear.ats1_n - 20.0) < 4.0
    assert saved.lineage is not None and saved.lineage.effects_added == ("sliding_friction",)
    assert len(saved.lineage.recordings) == 2
    # Progress went to stderr while it ran, stdout holds only the JSON.
    assert "round 1" in res.stderr and "done" in res.stderr


def test_cli_exits_2_with_the_structured_error_for_an_invalid_file(
    recording_files: list[Path], tmp_path: Path
) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,plate_force_N\n0,1\n")
    res = CliRunner().invoke(
        cli, ["discrepancy", "--vehicle", AGILA, str(recording_files[0]), str(bad), "--json"]
    )
    assert res.exit_code == 2
    err = json.loads(res.stdout)["error"]
    assert err["file"] == str(bad) and err["code"]
    res = CliRunner().invoke(cli, ["discrepancy", "--vehicle", AGILA, "--without", "x", str(bad)])
    assert res.exit_code == 1 and "--without" in res.stderr
    res = CliRunner().invoke(
        cli, ["discrepancy", "--vehicle", AGILA, "--save-as", "x", str(recording_files[0])]
    )
    assert res.exit_code == 1 and MODELS_DIR_ENV in res.stderr
