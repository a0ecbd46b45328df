"""The friction memory (knowledge/friction_memory.py): the grid posterior against a brute-force
integral, convergence to the true μ, monotonicity of the quantile in the evidence, the place
level catching a wet patch without dragging its material, and the file round trip."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate
from scipy.stats import norm

from friction_walk.knowledge.friction_memory import (ContactObservation, FrictionMemory, FrictionMemoryError,
                                                     grid_quantile)
from friction_walk.materials import load_materials

MATERIALS = load_materials()
K = len(MATERIALS)


def one_hot(name: str) -> np.ndarray:
    p = np.zeros(K)
    p[MATERIALS.by_name(name).id] = 1.0
    return p


def test_the_material_posterior_matches_a_brute_force_integral():
    memory = FrictionMemory(outlier_share=0.1)
    obs = [(0.55, False), (0.7, False), (0.95, True), (0.62, False)]
    for r, slipped in obs:
        memory.observe(ContactObservation(r, slipped, one_hot("wood")))
    wood = MATERIALS.by_name("wood")
    sigma, eps = memory.noise, memory.outlier_share
    grid = memory.grid

    def like(mu, r, slipped):
        z = (mu - r) / sigma
        return norm.cdf(-z) if slipped else norm.cdf(z)

    def mean_like(r, slipped):  # L̄: the likelihood's mean over μ uniform on [0, MU_MAX]
        return integrate.quad(lambda m: like(m, r, slipped), 0.0, grid[-1], points=[r], limit=200)[0] / grid[-1]

    means = {o: mean_like(*o) for o in obs}

    def density(mu):
        d = norm.pdf(mu, wood.friction_mean, wood.friction_std)
        for r, slipped in obs:
            d *= (1 - eps) * like(mu, r, slipped) + eps * means[(r, slipped)]
        return d

    total = integrate.quad(density, 0.0, grid[-1], points=[0.55, 0.62, 0.7, 0.95], limit=400)[0]
    p = memory.material_posterior("wood")
    cdf = np.cumsum(p) - p / 2  # each grid point's mass is a cell centred on it
    for x in (0.6, 0.7, 0.8, 0.9):
        exact = integrate.quad(density, 0.0, x, points=[0.55, 0.62, 0.7], limit=400)[0] / total
        assert cdf[int(round(x / (grid[1] - grid[0])))] == pytest.approx(exact, abs=1e-3), x


def test_the_posterior_converges_to_the_true_friction():
    rng = np.random.default_rng(7)
    memory = FrictionMemory()
    true_mu = 0.45  # a grass patch holding less than the table's 0.53 mean
    for _ in range(400):
        demand = rng.uniform(0.1, 0.9)
        measured = demand + rng.normal(0.0, memory.noise)
        memory.observe(ContactObservation(max(measured, 0.0), demand > true_mu, one_hot("grass")))
    p = memory.material_posterior("grass")
    mean = float(p @ memory.grid)
    assert mean == pytest.approx(true_mu, abs=0.02)
    assert true_mu - 0.06 < grid_quantile(p, memory.grid, 0.05) < true_mu


@settings(max_examples=60, deadline=None)
@given(history=st.lists(st.tuples(st.floats(0.05, 1.2), st.booleans()), max_size=6),
       ratio=st.floats(0.05, 1.2), material=st.sampled_from(["wood", "grass", "ceramic", "marble"]),
       share=st.floats(0.3, 1.0))
def test_no_slip_never_lowers_the_quantile_and_a_slip_never_raises_it(history, ratio, material, share):
    probs = share * one_hot(material) + (1 - share) * one_hot("carpet")

    def q(extra):
        memory = FrictionMemory()
        for r, s in [*history, *extra]:
            memory.observe(ContactObservation(r, s, probs))
        return memory.quantile(probs, 0.95)

    before = q([])
    assert q([(ratio, False)]) >= before - 1e-12
    assert q([(ratio, True)]) <= before + 1e-12


def test_a_wet_place_drags_itself_down_not_its_material():
    memory = FrictionMemory()
    ceramic = one_hot("ceramic")
    wet = memory.place_of(0.5, -0.3)
    for r in (0.32, 0.3, 0.35):  # three slips on the same wet tiles
        memory.observe(ContactObservation(r, True, ceramic, (wet,)))
    table_q = norm.ppf(0.05, 0.97, 0.05)
    assert memory.quantile(ceramic, 0.95, (wet,)) < 0.32  # the place: below what slipped there
    assert memory.quantile(ceramic, 0.95) == pytest.approx(table_q, abs=0.02)  # dry ceramic elsewhere
    elsewhere = memory.place_of(1.5, -0.3)
    assert memory.quantile(ceramic, 0.95, (elsewhere,)) == pytest.approx(table_q, abs=0.02)


def test_point_masses_stay_where_the_table_puts_them():
    memory = FrictionMemory()
    memory.observe(ContactObservation(0.4, False, one_hot("cloth")))
    assert memory.quantile(one_hot("cloth"), 0.95) == 0.0


def test_the_file_round_trips(tmp_path):
    memory = FrictionMemory(noise=0.04)
    memory.observe(ContactObservation(0.3, False, 0.7 * one_hot("wood") + 0.3 * one_hot("paper"), ((1, 2), (1, 3))))
    memory.observe(ContactObservation(0.5, True, one_hot("grass")))
    path = memory.save(tmp_path / "memory.npz")
    again = FrictionMemory.load(path)
    assert again.noise == 0.04 and len(again.observations) == 2
    assert again.observations[0].places == ((1, 2), (1, 3)) and again.observations[1].slipped
    for name in ("wood", "grass", "paper"):
        np.testing.assert_allclose(again.material_posterior(name), memory.material_posterior(name))
    np.testing.assert_allclose(again.place_posterior((1, 2), one_hot("wood")), memory.place_posterior((1, 2), one_hot("wood")))


def test_bad_files_and_observations_get_one_line_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(FrictionMemoryError, match="cannot read"):
        FrictionMemory.load(bad)
    np.savez(tmp_path / "other.npz", something=np.zeros(2))
    with pytest.raises(FrictionMemoryError, match="not a friction memory"):
        FrictionMemory.load(tmp_path / "other.npz")
    with pytest.raises(FrictionMemoryError, match="finite ratio"):
        ContactObservation(float("nan"), False, one_hot("wood"))
    with pytest.raises(FrictionMemoryError, match="class probabilities for"):
        FrictionMemory().observe(ContactObservation(0.2, False, np.ones(3)))


def test_the_planner_believes_the_posteriors_quantile_on_one_material():
    memory = FrictionMemory()
    assert memory.planning_materials(0.95) is memory.materials  # nothing learned: the table
    for r in (0.4, 0.42, 0.45):  # grass slipping at 0.4-0.45, everywhere
        memory.observe(ContactObservation(r, True, one_hot("grass")))
    table = memory.planning_materials(0.95)
    grass = table.by_name("grass")
    exact = memory.quantile(one_hot("grass"), 0.95)
    assert grass.friction_mean - norm.ppf(0.95) * grass.friction_std == pytest.approx(exact, abs=1e-9)
    assert exact < norm.ppf(0.05, 0.53, 0.10)  # lower than the table's
    assert table.by_name("wood") == MATERIALS.by_name("wood")  # no evidence: unchanged


def test_a_runs_contacts_become_one_observation_per_footstep():
    memory = FrictionMemory()
    wood = one_hot("wood").tolist()
    contacts = [  # one sole down through three stances (double, single, double), then another step
        {"stance": 0, "foot": "l", "x": 0.0, "y": 0.1, "yaw": 0.0, "measured_rcof": 0.1, "slipped": False, "probabilities": wood},
        {"stance": 1, "foot": "l", "x": 0.0, "y": 0.1, "yaw": 0.0, "measured_rcof": 0.3, "slipped": False, "probabilities": wood},
        {"stance": 2, "foot": "l", "x": 0.0, "y": 0.1, "yaw": 0.0, "measured_rcof": 0.2, "slipped": True, "probabilities": wood},
        {"stance": 2, "foot": "r", "x": 0.2, "y": -0.1, "yaw": 0.0, "measured_rcof": 0.2, "slipped": False, "probabilities": None},
    ]
    assert memory.observe_contacts(contacts, (0.24, 0.13)) == 1  # the unseen footstep left out
    (obs,) = memory.observations
    assert obs.ratio == 0.3 and obs.slipped
    cells = set(obs.places)
    assert memory.place_of(0.0, 0.1) in cells and memory.place_of(0.11, 0.16) in cells and len(cells) >= 6


@settings(max_examples=80, deadline=None)
@given(history=st.lists(st.tuples(st.floats(0.05, 1.2), st.booleans(), st.integers(0, 6)), max_size=5),
       ratio=st.floats(0.05, 1.2), material=st.sampled_from(["wood", "grass", "ceramic"]),
       where=st.integers(0, 6))
def test_at_a_place_no_slip_never_lowers_the_quantile_and_a_slip_never_raises_it(history, ratio, material, where):
    """The same monotonicity where the planner reads a place (cells along a row, some touched)."""
    probs = one_hot(material)
    place = ((3, 0),)

    def q(extra):
        memory = FrictionMemory()
        for r, s, cell in [*history, *extra]:
            memory.observe(ContactObservation(r, s, probs, ((cell, 0),)))
        return memory.quantile(probs, 0.95, place)

    before = q([])
    assert q([(ratio, False, where)]) >= before - 1e-12
    assert q([(ratio, True, where)]) <= before + 1e-12


def test_steps_that_held_leave_a_place_at_its_materials_quantile():
    """Held evidence is no sign of "unlike its material": no cap, the material's quantile (the
    baseline outlier share ε is what the planner accepts everywhere it has not stepped)."""
    memory = FrictionMemory()
    ceramic = one_hot("ceramic")
    table_q = memory.quantile(ceramic, 0.95)
    for r in (0.05, 0.1, 0.3):
        memory.observe(ContactObservation(r, False, ceramic, ((0, 0), (0, 1))))
    assert memory.quantile(ceramic, 0.95, ((0, 0),)) >= table_q - 1e-12
    xy = np.array([[0.01, 0.01], [0.2, 0.2]])
    assert np.all(np.isinf(memory.friction_caps(xy, np.stack([ceramic, ceramic]), 0.95)))


def test_a_slip_caps_ground_that_looks_the_same_nearby_only():
    """One slip at 0.2 on ceramic at the origin: the cells it touched cap at about the 5 % point
    of [0, 0.2]; ceramic 0.2 m away is capped higher but still low (tempered evidence: wet patches
    are larger than a sole), ceramic beyond 3ℓ = 0.3 m and wood next door are not capped at all."""
    memory = FrictionMemory()
    ceramic, wood = one_hot("ceramic"), one_hot("wood")
    memory.observe(ContactObservation(0.2, True, ceramic, ((0, 0), (1, 0))))
    xy = np.array([[0.02, 0.02], [0.27, 0.02], [0.50, 0.02], [0.02, 0.07]])
    probs = np.stack([ceramic, ceramic, ceramic, wood])
    caps = memory.friction_caps(xy, probs, 0.95)
    assert caps[0] < 0.03
    assert caps[0] < caps[1] < memory.quantile(ceramic, 0.95)
    assert np.isinf(caps[2]) and np.isinf(caps[3])
    assert memory.quantile(ceramic, 0.95) > 0.85  # the material barely moves


def test_a_copy_is_what_a_plan_reads_while_learning_goes_on():
    memory = FrictionMemory()
    memory.observe(ContactObservation(0.2, True, one_hot("ceramic"), ((0, 0),)))
    snapshot = memory.copy()
    memory.observe(ContactObservation(0.1, True, one_hot("wood"), ((5, 5),)))
    assert len(snapshot.observations) == 1 and len(memory.observations) == 2
    xy = np.array([[0.01, 0.01]])
    np.testing.assert_array_equal(snapshot.friction_caps(xy, one_hot("ceramic")[None], 0.95),
                                  memory.friction_caps(xy, one_hot("ceramic")[None], 0.95))
