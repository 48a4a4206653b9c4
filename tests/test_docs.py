"""The documents the README links to: inside the repository, and the spec's own words."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT.parent / "shared" / "spec"  # the specification beside the repository
DOCS = ("domain.md", "recording-format.md")


@pytest.mark.parametrize("name", DOCS)
def test_docs_are_the_spec(name: str) -> None:
    if not SPEC.is_dir():
        pytest.skip(f"no specification at {SPEC} to compare with")
    assert (ROOT / "docs" / name).read_text() == (SPEC / name).read_text(), (
        f"docs/{name} differs from {SPEC / name}: copy it again"
    )


def test_readme_links_resolve_inside_the_repository() -> None:
    readme = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)#]+)\)", readme) + re.findall(
        r"`((?:docs|models)/[^`]+)`", readme
    )
    assert "docs/recording-format.md" in targets and "docs/domain.md" in targets
    for target in targets:
        if "://" in target or "*" in target:
            continue
        assert (ROOT / target).exists(), target
    assert "../shared" not in readme
