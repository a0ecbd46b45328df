"""config/wholebody.yaml and the parameter dataclasses agree, and bad files are reported."""

from __future__ import annotations

import pytest

from friction_walk.config import ConfigError
from friction_walk.wholebody.params import WholeBodyParams, load_wholebody_params


def test_yaml_defaults_equal_dataclass_defaults():
    assert load_wholebody_params() == WholeBodyParams()


def test_paper_values():
    p = WholeBodyParams()
    assert p.collision.alpha == 50.0 and p.collision.d_safe == 0.025


def test_unknown_key_is_named(tmp_path):
    path = tmp_path / "wb.yaml"
    path.write_text("collision: {alfa: 3}\n")
    with pytest.raises(ConfigError, match="alfa"):
        load_wholebody_params(path)


def test_bad_value_is_named(tmp_path):
    path = tmp_path / "wb.yaml"
    path.write_text("sqp: {max_iterations: many}\n")
    with pytest.raises(ConfigError, match="max_iterations"):
        load_wholebody_params(path)


def test_the_qp_solver_is_one_of_the_known(tmp_path):
    path = tmp_path / "wb.yaml"
    path.write_text("sqp: {qp_solver: osqp}\n")
    assert load_wholebody_params(path).sqp.qp_solver == "osqp"
    path.write_text("sqp: {qp_solver: gurobi}\n")
    with pytest.raises(ConfigError, match="qp_solver.*piqp, osqp"):
        load_wholebody_params(path)


def test_missing_sections_keep_defaults(tmp_path):
    path = tmp_path / "wb.yaml"
    path.write_text("stabilization: {sample_rate: 100}\n")
    p = load_wholebody_params(path)
    assert p.stabilization.sample_rate == 100.0 and p.sqp == WholeBodyParams().sqp
