"""The separate rotor's headline changes against the paper's lumped rotor, traced to their causes
(studies.motor_rotor.attribution, docs/motor-rotor.md). With the rotor defaults the study had
before they were sourced (OLD_ROTOR_DEFAULTS: Mr 200 kg, Kcp 5e5 N/m), the figures an audit
measured with its own code: wheel force -33 %, frame -10 %, car body +25 %, motor vertical
-45 %, the frame pitch mode 3.1 Hz (zeta 0.98) -> 5.1 Hz (zeta 0.51); keeping the 700 kg on the
wheelset -1.6 % (wheel) and -1 % (frame); a lumped model with Kpz = 6.75e5 gives the separate
rotor's car body; Kcp = 5e4 leaves the car body within 1 %; Mr = 120 kg gives the motor -59 %."""
from __future__ import annotations

import pytest

from mbs import Parameters
from studies.motor_rotor import OLD_ROTOR_DEFAULTS, attribution, headline

OLD = Parameters().replace(**OLD_ROTOR_DEFAULTS)


def _change(a, b, key):
    return a[key] / b[key] - 1


def test_the_audits_figures_with_the_old_defaults():
    lumped, separate = headline(OLD, "lumped"), headline(OLD, "separate")
    ch = lambda k: _change(separate, lumped, k)
    assert ch("wheel1_force_std") == pytest.approx(-0.33, abs=0.005)
    assert ch("frame1_z_acc_rms") == pytest.approx(-0.10, abs=0.005)
    assert ch("carbody_z_acc_rms") == pytest.approx(+0.25, abs=0.005)
    assert ch("motor1_z_acc_rms") == pytest.approx(-0.45, abs=0.005)
    assert (lumped["frame_pitch_hz"], lumped["frame_pitch_zeta"]) == pytest.approx((3.1, 0.98), abs=0.03)
    assert (separate["frame_pitch_hz"], separate["frame_pitch_zeta"]) == pytest.approx((5.1, 0.51), abs=0.05)
    kept = headline(OLD.replace(Mw_includes_rotor=False), "separate")      # 700 kg stay
    assert _change(kept, lumped, "wheel1_force_std") == pytest.approx(-0.016, abs=0.002)
    assert _change(kept, lumped, "frame1_z_acc_rms") == pytest.approx(-0.010, abs=0.002)
    stiff = headline(OLD.replace(Kpz=6.75e5), "lumped")           # the coupling as a 2nd primary
    assert stiff["carbody_z_acc_rms"] == pytest.approx(separate["carbody_z_acc_rms"], rel=0.005)
    soft = headline(OLD.replace(Kcp=5e4), "separate")
    assert abs(_change(soft, lumped, "carbody_z_acc_rms")) < 0.01
    light = headline(OLD.replace(Mr=120.0), "separate")
    assert _change(light, lumped, "motor1_z_acc_rms") == pytest.approx(-0.59, abs=0.005)


def test_the_attribution_steps_end_at_the_two_models_and_name_the_causes():
    rows = attribution(OLD)
    assert rows[0] == {"step": rows[0]["step"], "motor_rotor": "lumped", **headline(OLD, "lumped")}
    assert rows[-1] == {"step": rows[-1]["step"], "motor_rotor": "separate", **headline(OLD, "separate")}
    lumped, moved, coupled = rows[0], rows[1], rows[2]
    # the wheel force falls with the mass leaving the wheelset, the car body rises with the coupling
    assert _change(moved, lumped, "wheel1_force_std") == pytest.approx(-0.33, abs=0.01)
    assert abs(_change(moved, lumped, "carbody_z_acc_rms")) < 0.06
    assert _change(coupled, moved, "carbody_z_acc_rms") > 0.25
    assert coupled["frame_pitch_hz"] == pytest.approx(5.06, abs=0.02)
