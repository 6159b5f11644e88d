import json
import shutil
import subprocess
import sys

import pytest

from flows.cli import main


def test_tin_on_builtin_terrain_json(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["tin", "--json", "--max-triangles", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["builtin"] and out["triangles"] <= 20 and out["max_below_m"] < 1e-9
    assert out["box_m"] == [2700.0, 4200.0, 500.0, 2600.0]
    assert out["max_error_m"] > 0 and out["tin_s"] >= 0


def test_tin_on_a_built_in_terrain_by_name(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["tin", "builtin:headland", "--json", "--max-triangles", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["builtin"] and "builtin-headland-dem-" in out["dem"]
    assert out["box_m"] == [2700.0, 4200.0, 500.0, 2600.0]
    assert main(["tin", "--json", "--max-triangles", "20"]) == 0
    assert json.loads(capsys.readouterr().out)["dem"] != out["dem"]


def test_tin_on_a_user_dem_with_defaults(jacksboro_tif, capsys):
    assert main(["tin", str(jacksboro_tif), "--cell", "300", "--max-error", "15",
                 "--max-triangles", "500"]) == 0
    text = capsys.readouterr().out
    assert "true max error" in text and "triangles" in text


def test_errors_exit_2_with_the_file_named(tmp_path, capsys):
    assert main(["tin", str(tmp_path / "missing.tif")]) == 2
    assert "missing.tif: DEM file not found" in capsys.readouterr().err
    assert main(["tin", "--box", "0", "-5", "0", "5"]) == 2
    assert "empty" in capsys.readouterr().err


def test_console_script(tmp_path):
    exe = shutil.which("dtnplan", path=f"{sys.prefix}/bin") or shutil.which("dtnplan")
    assert exe, "the dtnplan console script is not installed"
    res = subprocess.run([exe, "tin", "--json"], capture_output=True, text=True,
                         env={"DTNPLAN_ARTIFACTS": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["triangles"] <= 32


def _hgt_tile(path):
    """A whole 3'' SRTM tile (1201 x 1201 samples) of rolling relief."""
    import numpy as np

    n = 1201
    lat = 64 - np.arange(n)[:, None] / 1200.0 + 0 * np.arange(n)[None, :]
    lon = 10 + np.arange(n)[None, :] / 1200.0 + 0 * lat
    np.rint(100 + 300 * np.sin(lat * 20) * np.cos(lon * 15)).astype(">i2").tofile(path)
    return path


def test_an_explicit_error_target_given_alone_is_honoured(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["tin", "--json", "--max-error", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["max_triangles"] is None and out["stop_reason"] != "max_triangles"
    assert out["max_error_m"] <= 5.0 + 1e-6 and out["triangles"] > 32
    assert main(["tin", "--max-error", "5", "--max-triangles", "32"]) == 0  # a budget given stops it, loudly
    assert "WARNING: the triangle budget (32) stopped the TIN" in capsys.readouterr().out


def test_the_default_cell_is_the_dems_resolution_and_a_huge_grid_is_refused(tmp_path, capsys):
    import math
    import time

    tile = _hgt_tile(tmp_path / "N63E010.hgt")
    assert main(["tin", str(tile), "--json", "--box", "-2000", "2000", "-2000", "2000"]) == 0
    out = json.loads(capsys.readouterr().out)
    # 3'' of longitude at the tile's centre (63.5 N): the finer of its two spacings
    expected = 3 / 3600 * math.pi * 6371008.8 / 180 * math.cos(math.radians(63.5))
    assert out["cell_m"] == pytest.approx(expected, rel=1e-3)
    t0 = time.perf_counter()
    assert main(["tin", str(tile), "--cell", "10"]) == 2  # the whole tile at 10 m: 54 million nodes
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 5.0
    assert "N63E010.hgt" in err and "grid nodes" in err and "coarser cell (at least 17 m)" in err
