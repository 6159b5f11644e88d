import json
import shutil
import subprocess
import sys

from flows.cli import main


def test_tin_on_builtin_terrain_json(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    assert main(["tin", "--json", "--max-triangles", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["builtin"] and out["triangles"] <= 20 and out["max_below_m"] < 1e-9
    assert out["box_m"] == [2700.0, 4200.0, 500.0, 2600.0]
    assert out["max_error_m"] > 0 and out["tin_s"] >= 0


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
