"""Machine TOML files: the same fields as the presets, errors that name the field."""

import pytest

from contourlab.machine import Machine, MachineError


def write(tmp_path, text):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_file_round_trip(tmp_path):
    p = write(tmp_path, "[machine]\nts = 0.0005\n[axes.X]\nkp = 0.8\n[axes.Z]\nplant_order = 1\ntau = 0.001\n")
    m = Machine.load(str(p))
    assert m.name == "m" and m.axis_names == "XZ" and m.ts == 0.0005
    assert m.axis("X").kp == 0.8 and m.axis("Z").plant_order == 1
    core = m.to_core()
    assert core.substeps == 3  # 0.5 ms split into sub-steps of at most 0.2 ms
    core.validate()


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[axes.X]\nkv = -3\n", "axes.X.kv"),
        ("[axes.X]\nkvv = 3\n", "axes.X.kvv: unknown field"),
        ("[machine]\nts = 0\n[axes.X]\n", "machine.ts"),
        ("[machine]\nprofile = 'round'\n[axes.X]\n", "machine.profile"),
        ("[axes.X]\nkp = 'high'\n", "axes.X.kp: expected a number"),
        ("[machine]\n", "needs at least one [axes.<letter>]"),
        ("[axes.Q]\n", "axes.Q"),
        ("[axes.X\n", "invalid TOML"),
        ("[axis_defaults]\nzeta = -1\n[axes.X]\n", "zeta"),
    ],
)
def test_bad_file_names_field(tmp_path, text, needle):
    p = write(tmp_path, text)
    with pytest.raises(MachineError) as info:
        Machine.load(str(p))
    assert needle in str(info.value)
    assert str(p) in str(info.value)


def test_unknown_preset():
    with pytest.raises(MachineError, match="unknown machine 'nope'.*paper-xy"):
        Machine.load("nope")
