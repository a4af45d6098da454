from __future__ import annotations

import pytest
from balance_control.core.lip import LipParams, lip_params_from_subject


@pytest.fixture(scope="session")
def subject_lip() -> LipParams:
    # default subject of config/subject.yaml (Winter 2009 table, 1.75 m, 75 kg)
    return lip_params_from_subject(
        mass=75.0, thigh_mass=7.5, shank_mass=3.4875, foot_mass=1.0875, hat_mass=50.85,
        hip_height=0.0683 + 0.4305 + 0.429, hat_com_above_hip=0.1885, thigh_length=0.429,
        thigh_com_from_hip=0.1857, shank_com_from_knee=0.1864, ankle_height=0.0683,
    )
