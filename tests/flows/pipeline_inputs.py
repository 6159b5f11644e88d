"""Inputs of the pipeline tests: a tiny relay scenario file and a flat DEM in a local metric frame."""

from __future__ import annotations

import numpy as np
import yaml

from terrain.geotiff import write_geotiff
from tests.conftest import north_up
from tests.planner.tiny import GROUND_M, relay_scenario

ORIGIN = [60.0, 10.0, 0.0]


def write_inputs(directory, l_max_db=94.0, max_triangles=8, tightening="itm", vehicles=2):
    sc = relay_scenario(0.0, vehicles=vehicles).model_copy(update={"horizon_s": 80.0})
    data = sc.model_dump(mode="json")
    data["communication"]["l_max_db"] = l_max_db
    data["communication"]["tightening"] = tightening
    # the paper's polytope: R_con 750 m reaches past free space's 94 dB (500 m), so the loop has links to tighten
    data["communication"]["paper_polytope"] = True
    data["tin"]["max_triangles"] = max_triangles
    data["tin"]["cell_m"] = 50.0
    data["solver"] = {"time_limit_s": 20.0, "mip_gap": 0.05, "threads": 1, "seed": 0}
    scenario_path = directory / "tiny-relay.yaml"
    scenario_path.write_text(yaml.safe_dump(data))
    dem = directory / "flat.tif"
    heights = np.full((24, 44), GROUND_M, dtype=np.float32)  # 50 m cells over x -100..2100, y -100..1100
    write_geotiff(dem, heights, north_up(-100.0, 1100.0, 50.0, 50.0), None)
    return scenario_path, dem
