"""Bad input through the command line: exit status 2, one line per problem naming the key (or
the option), no traceback, and nothing written, for each class of mistake a user makes:
non-finite and absurd values, sizes beyond the memory, output paths that cannot be used,
out-of-range options, unreadable files, a fixed time step above the stable one."""

from __future__ import annotations

import pytest

from ldem.cli import main
from tests.support.configs import write_tension

def config(tmp_path, **changes):
    return write_tension(tmp_path, **changes)


RIGID = """
[[rigid_bodies]]
name = "roller"
shape = "{shape}"
{size}
position = [0.002, 0.003]
node_set = "{node_set}"
"""
CONFIG_CASES = [
    (dict(displacement="nan"), "loads[0].displacement = nan m"),
    (dict(displacement="inf"), "loads[0].displacement = inf m"),
    (dict(duration="inf"), "loads[0].duration = inf s"),
    (dict(t_end="nan"), "solver.t_end = nan s"),
    (dict(t_end="-1.0"), "solver.t_end = -1.0 s"),
    (dict(spacing="inf"), "lattice.spacing = inf m"),
    (dict(spacing="0.0"), "lattice.spacing = 0.0 m"),
    (dict(shape="[3000, 3000, 3000]"), "model size"),
    (dict(shape="[4, 2, 0]"), "lattice.shape"),
    (dict(spacing="1e-300"), "lattice.spacing = 1e-300 m"),
    (dict(t_end="1e6"), "solver.t_end = 1e+06 s"),                # an absurd number of steps
    (dict(solver_extra="dt = 1.0"), "solver.dt = 1 s: above the critical time step"),
    (dict(solver_extra="damping_ratio = 0.05"), "solver.damping_ratio = 0.05: needs solver.damping_frequency"),
    (dict(solver_extra="energy_tolerance = inf"), "solver.energy_tolerance = inf"),
    (dict(lattice_extra="fracture_area = -0.1"), "lattice.fracture_area = -0.1"),
    (dict(material_extra="sigma_c = -5e5"), "materials.core.sigma_c = -500000.0 Pa"),
    (dict(material_extra="densification_strain = 0.5"), "materials.core.densification_strain = 0.5: needs"),
    (dict(material_extra="sigma_c = 5e5\ndensification_strain = 0.01"),
     "materials.core.densification_strain = 0.01: must be > sigma_c / E"),
    (dict(lattice_extra='voids = [{ box_min = [-1.0, -1.0, -1.0], box_max = [1.0, 1.0, 1.0] }]'), "lattice.voids"),
    (dict(tables_extra=RIGID.format(shape="cylinder", size="", node_set="right")), "rigid_bodies[0]"),
    (dict(tables_extra=RIGID.format(shape="pad", size="width = 0.004\nedge_radius = 0.003", node_set="right")),
     "edge_radius = 0.003 m: must be <= width / 2 = 0.002 m"),
    (dict(tables_extra=RIGID.format(shape="cylinder", size="radius = 0.01", node_set="top")),
     "rigid_bodies[0].node_set = 'top'"),
    (dict(tables_extra=RIGID.format(shape="cylinder", size="radius = -0.01", node_set="right")),
     "rigid_bodies[0].radius = -0.01 m"),
]


@pytest.mark.parametrize("changes, key", CONFIG_CASES, ids=[c[1].split(" ")[0] + str(i) for i, c in enumerate(CONFIG_CASES)])
def test_bad_config_exits_2_naming_the_key(tmp_path, capsys, changes, key):
    out = tmp_path / "out"
    assert main(["run", str(config(tmp_path, **changes)), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("error: ") for line in lines)
    assert any(key in line for line in lines), err
    assert not out.exists()


def test_binary_and_missing_configs(tmp_path, capsys):
    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)))
    assert main(["run", str(binary), "--out", str(tmp_path / "o")]) == 2
    assert main(["run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not a text file" in err and "no such file" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("options, key", [
    (["--realizations", "0"], "--realizations = 0"),
    (["--checkpoint-minutes", "-1"], "--checkpoint-minutes = -1.0"),
    (["--checkpoint-steps", "0"], "--checkpoint-steps = 0"),
    (["--seeds", "1..100000000"], "--seeds"),
    (["--seeds", "3,3"], "seeds repeated"),
    (["--threads", "0"], "--threads = 0"),
])
def test_bad_run_options(tmp_path, capsys, options, key):
    out = tmp_path / "out"
    assert main(["run", str(config(tmp_path)), "--out", str(out), "-q", *options]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err
    assert not out.exists()


def test_bad_sweep_options(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(config(tmp_path)), "--out", str(out), "--threads-per-task", "0", "--seeds", "1"]) == 2
    assert "--threads-per-task = 0" in capsys.readouterr().err
    assert not out.exists()


def test_output_paths_that_cannot_be_used(tmp_path, capsys):
    cfg = config(tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert main(["run", str(cfg), "--out", str(a_file)]) == 2
    assert main(["run", str(cfg), "--out", str(a_file / "sub")]) == 2
    assert main(["export-dyna", str(cfg), "--out", str(tmp_path)]) == 2          # a folder, not a deck
    assert main(["export-dyna", str(cfg), "--out", str(a_file)]) == 2           # exists: needs --force
    err = capsys.readouterr().err
    assert "is a file, not a folder" in err and "lies under" in err and "is a folder" in err and "--force" in err
    assert a_file.read_text() == "x"


def test_a_folder_holding_a_run_is_refused_then_replaced_with_force(tmp_path, capsys):
    cfg, out = config(tmp_path), tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "-q"]) == 0
    (out / "old_figure.png").write_text("stale")
    assert main(["run", str(cfg), "--out", str(out), "-q"]) == 2
    assert "holds an earlier run" in capsys.readouterr().err
    assert main(["run", str(cfg), "--out", str(out), "-q", "--force"]) == 0
    assert not (out / "old_figure.png").exists() and (out / "summary.json").exists() and (out / "run.log").exists()
