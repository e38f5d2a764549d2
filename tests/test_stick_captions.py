"""Stick-figure colour keys name only the legs a robot has (a one-legged robot has no "left leg")."""

from __future__ import annotations

from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.report.stick import _edge_side, _legs_caption

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _typed_edges(problem: str) -> list[tuple[int, int, str]]:
    biped = api.model(api.load(PROBLEMS / problem))
    _, names, edges = biped.skeleton
    return [(a, b, _edge_side(names, (a, b))) for a, b in edges]


@pytest.mark.parametrize(("problem", "caption"), [
    ("biobiped1_hopping.yaml", "red: right leg, blue: left leg (drawn underneath)"),
    ("one_leg_hopping.yaml", ""),
])
def test_caption_names_only_the_legs_drawn(problem: str, caption: str) -> None:
    assert _legs_caption(_typed_edges(problem)) == caption
