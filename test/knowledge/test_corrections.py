"""Operator corrections (knowledge/corrections.py): the polygon test against a brute-force grid,
the region taking its material for sure, and every bad correction refused with one line."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from friction_walk.knowledge.corrections import (CorrectionError, apply_corrections, load_corrections,
                                                 make_correction, polygon_contains)
from friction_walk.materials import load_materials
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.scenario import load_scenario
from friction_walk.paths import SCENARIO_DIR

MATERIALS = load_materials()


@settings(max_examples=40, deadline=None)
@given(n=st.integers(3, 9), seed=st.integers(0, 10_000))
def test_star_polygons_contain_exactly_the_points_within_their_radius(n, seed):
    """A star-shaped polygon (vertices at sorted angles): a point is inside iff its distance from
    the centre is below the boundary's there (exact by construction, away from the boundary)."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    if np.max(np.diff(np.r_[angles, angles[0] + 2 * np.pi])) >= np.pi:
        angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    radii = rng.uniform(0.5, 1.0, n)
    poly = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    pts = rng.uniform(-1.1, 1.1, (400, 2))
    got = polygon_contains(poly, pts)
    # the boundary's radius along each point's direction: the edge between the neighbouring vertices
    theta = np.arctan2(pts[:, 1], pts[:, 0]) % (2 * np.pi)
    want = np.zeros(len(pts), bool)
    near = np.zeros(len(pts), bool)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        t0, t1 = angles[i], angles[(i + 1) % n] + (2 * np.pi if i == n - 1 else 0.0)
        for shift in (0.0, 2 * np.pi):
            sel = (theta + shift >= t0) & (theta + shift < t1)
            d = np.array([np.cos(theta[sel]), np.sin(theta[sel])]).T
            edge = b - a
            # ray d·s meets a + edge·u: solve [d, -edge] [s, u] = a
            det = d[:, 0] * (-edge[1]) - d[:, 1] * (-edge[0])
            s = (a[0] * (-edge[1]) - a[1] * (-edge[0])) / det
            r = np.hypot(pts[sel, 0], pts[sel, 1])
            want[sel] = r < s
            near[sel] = np.abs(r - s) < 1e-6
    assert np.array_equal(got[~near], want[~near])


def test_a_region_takes_its_material_for_sure():
    scenario = load_scenario(SCENARIO_DIR / "lab_wood_ceramic.yaml")
    cloud = ground_truth_cloud(scenario)
    c = make_correction("cloth", [[0.4, -0.3], [0.8, -0.3], [0.8, 0.0], [0.4, 0.0]])
    out = apply_corrections(cloud, [c], 0.95)
    xy = cloud.xyz[:, :2]
    inside = (xy[:, 0] > 0.4) & (xy[:, 0] < 0.8) & (xy[:, 1] > -0.3) & (xy[:, 1] < 0.0)
    cloth = MATERIALS.names.index("cloth")
    assert inside.sum() > 100
    assert np.all(out.material[inside] == cloth) and np.all(out.friction_quantile[inside] == 0.0)
    assert np.all(out.probabilities[inside].argmax(1) == cloth) and np.allclose(out.probabilities[inside].sum(1), 1)
    border = polygon_contains(c.polygon, xy)
    assert np.array_equal(out.material[~border], cloud.material[~border])  # nothing else changes
    assert np.array_equal(out.friction_quantile[~border], cloud.friction_quantile[~border])


@pytest.mark.parametrize("material, polygon, frame, match", [
    ("velvet", [[0, 0], [1, 0], [1, 1]], "map", "unknown material 'velvet'"),
    ("cloth", [[0, 0], [1, 1], [1, 0], [0, 1]], "map", "intersects itself"),
    ("cloth", [[0, 0], [1, 0], [2, 0]], "map", "no area"),
    ("cloth", [[0, 0], [1, 0]], "map", "3 or more distinct vertices"),
    ("cloth", [[0, 0], [1, 0], [1, float("nan")]], "map", "finite"),
    ("cloth", [[0, 0], [1, 0], [1, 1]], "odom", "frame 'odom'"),
])
def test_bad_corrections_are_refused_with_one_line(material, polygon, frame, match):
    with pytest.raises(CorrectionError, match=match) as err:
        make_correction(material, polygon, frame)
    assert "\n" not in str(err.value)


def test_a_corrections_file_is_read_and_a_bad_one_says_which_region(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump({"frame": "map", "regions": [
        {"material": "cloth", "polygon": [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]}]}))
    (c,) = load_corrections(good)
    assert c.material == "cloth" and c.polygon.shape == (4, 2)  # the closing vertex dropped
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"regions": [{"material": "cloth", "polygon": [[0, 0], [1, 0], [1, 1]]},
                                               {"material": "cloth", "polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}))
    with pytest.raises(CorrectionError, match="region 1: the polygon intersects itself"):
        load_corrections(bad)
    with pytest.raises(CorrectionError, match="cannot read corrections"):
        load_corrections(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- a\n")
    with pytest.raises(CorrectionError, match="list 'regions'"):
        load_corrections(tmp_path / "list.yaml")


def test_the_plan_command_walks_around_a_corrected_region_and_refuses_a_bad_file(tmp_path, capsys):
    """lab_wood_ceramic's straight walk crosses x 0.35-0.65 near y = 0; corrected to cloth there,
    no sole touches the region; a bad file is exit code 2 with one line."""
    from friction_walk.cli import main
    from friction_walk.planning.footsteps import FootstepPlan
    from friction_walk.scenario import FootPose

    square = [[0.35, -0.25], [0.65, -0.25], [0.65, 0.05], [0.35, 0.05]]
    corrections = tmp_path / "corrections.yaml"
    corrections.write_text(yaml.safe_dump({"regions": [{"material": "cloth", "polygon": square}]}))
    def touches(plan_dir) -> bool:
        from friction_walk.model.dimensions import sole_size

        plan = FootstepPlan.load(plan_dir / "plan.json")
        assert plan.plan_found
        hits = False
        for st in plan.stances:
            for f in st.contacts().values():
                corners = FootPose(f.x, f.y, f.yaw).corners(sole_size())
                hits |= bool(polygon_contains(np.array(square), corners).any())
        return hits

    scenario = str(SCENARIO_DIR / "lab_wood_ceramic.yaml")
    assert main(["plan", scenario, "--out", str(tmp_path / "plain")]) == 0
    assert touches(tmp_path / "plain")  # the region is on the way
    assert main(["plan", scenario, "--out", str(tmp_path / "corrected"), "--corrections", str(corrections)]) == 0
    assert not touches(tmp_path / "corrected")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"regions": [{"material": "velvet", "polygon": square}]}))
    capsys.readouterr()
    assert main(["plan", scenario, "--out", str(tmp_path / "bad"), "--corrections", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown material 'velvet'" in err and "\n" not in err
