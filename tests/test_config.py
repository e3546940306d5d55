from dataclasses import dataclass, field

import pytest

from facet_trl.config import ConfigError, from_dict, to_dict
from facet_trl.envs import DomainRandConfig, LeggedEnvConfig


@dataclass
class Inner:
    gain: float = 1.0
    span: tuple[float, float] = (0.0, 1.0)


@dataclass
class Outer:
    steps: int = 3
    name: str = "x"
    inner: Inner = field(default_factory=Inner)


def test_from_dict_builds_nested_and_converts():
    cfg = from_dict(Outer, {"steps": 5, "inner": {"gain": 2, "span": [0.5, 0.7]}})
    assert cfg.steps == 5 and cfg.inner.gain == 2.0 and cfg.inner.span == (0.5, 0.7)
    assert to_dict(cfg) == {"steps": 5, "name": "x", "inner": {"gain": 2.0, "span": [0.5, 0.7]}}


@pytest.mark.parametrize(
    "data, message",
    [
        ({"stepz": 1}, "unknown key 'stepz'"),
        ({"inner": {"gian": 1.0}}, "unknown key 'inner.gian'"),
        ({"steps": 1.5}, "steps: expected an integer"),
        ({"steps": True}, "steps: expected an integer"),
        ({"inner": {"span": [1.0]}}, "inner.span: expected 2 values"),
        ({"inner": 3}, "inner: expected a mapping"),
        ({"name": 4}, "name: expected a string"),
    ],
)
def test_from_dict_names_the_bad_key(data, message):
    with pytest.raises(ConfigError, match=message):
        from_dict(Outer, data)


@pytest.mark.parametrize(
    "data, message",
    [
        ({"robot": "spot"}, "unknown robot 'spot'"),
        ({"num_envs": 0}, "num_envs must be >= 1"),
        ({"contact": "soft"}, "unknown contact preset 'soft'"),
        ({"action_filter": "sometimes"}, "action_filter"),
        ({"randomization": {"foot_friction": [2.0, 1.0]}}, "randomization.foot_friction"),
        ({"randomization": {"frcition": [1.0, 2.0]}}, "unknown key 'randomization.frcition'"),
    ],
)
def test_env_config_rejects_bad_values(data, message):
    with pytest.raises(ConfigError, match=message):
        from_dict(LeggedEnvConfig, data)


def test_randomization_terms_switch_off_individually():
    cfg = from_dict(DomainRandConfig, {"enabled": True, "foot_friction": None})
    assert not cfg.active("foot_friction") and cfg.active("kp_scale") and cfg.per_env_models
    assert not from_dict(DomainRandConfig, {}).per_env_models
