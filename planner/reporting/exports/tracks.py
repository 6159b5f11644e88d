"""KML (altitudeMode absolute: above mean sea level) and GeoJSON (RFC 7946: heights above the WGS 84
ellipsoid, h = MSL + N with N from the geoid model at the origin, terrain.geoid) tracks of a plan,
with waypoints and base stations.

Each vehicle's track runs from its start to its landing (the step it reaches the landing waypoint;
then a pilot takes over), not on to the horizon. In KML each vehicle has a timed ``gx:Track`` and,
for readers without the gx extension (GDAL's plain KML driver), a ``LineString`` of the same route.
"""

from __future__ import annotations

import datetime as dt
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd

from planner.reporting.exports.geo import ELLIPSOID, MSL, to_geodetic
from planner.reporting.exports.missions import flown_rows

KML_NS = "http://www.opengis.net/kml/2.2"
GX_NS = "http://www.google.com/kml/ext/2.2"


def iso(t0: dt.datetime, seconds: float) -> str:
    return (t0 + dt.timedelta(seconds=float(seconds))).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def kml_document(frame, scenario, trajectory: pd.DataFrame, t0: dt.datetime, run_id: str) -> str:
    ET.register_namespace("", KML_NS)
    ET.register_namespace("gx", GX_NS)
    kml = ET.Element(f"{{{KML_NS}}}kml")
    doc = ET.SubElement(kml, f"{{{KML_NS}}}Document")
    ET.SubElement(doc, f"{{{KML_NS}}}name").text = f"dtnplan {run_id}: {scenario.name}"
    ET.SubElement(doc, f"{{{KML_NS}}}description").text = f"altitudes: {MSL} (altitudeMode absolute)"
    for vehicle, rows in trajectory.sort_values("step").groupby("vehicle", sort=False):
        rows = flown_rows(rows)
        geo = to_geodetic(frame, rows[["x_m", "y_m", "z_m"]].to_numpy())
        pm = ET.SubElement(doc, f"{{{KML_NS}}}Placemark")
        ET.SubElement(pm, f"{{{KML_NS}}}name").text = vehicle
        track = ET.SubElement(pm, f"{{{GX_NS}}}Track")
        ET.SubElement(track, f"{{{KML_NS}}}altitudeMode").text = "absolute"
        for t in rows.t_s:
            ET.SubElement(track, f"{{{KML_NS}}}when").text = iso(t0, t)
        for lat, lon, h in zip(geo.lat_deg, geo.lon_deg, geo.msl_m):
            ET.SubElement(track, f"{{{GX_NS}}}coord").text = f"{lon:.10f} {lat:.10f} {h:.4f}"
        route = ET.SubElement(doc, f"{{{KML_NS}}}Placemark")
        ET.SubElement(route, f"{{{KML_NS}}}name").text = f"{vehicle} route"
        line = ET.SubElement(route, f"{{{KML_NS}}}LineString")
        ET.SubElement(line, f"{{{KML_NS}}}altitudeMode").text = "absolute"
        ET.SubElement(line, f"{{{KML_NS}}}coordinates").text = " ".join(
            f"{lon:.10f},{lat:.10f},{h:.4f}" for lat, lon, h in zip(geo.lat_deg, geo.lon_deg, geo.msl_m))
    points = [(f"{t.name}[{k}]", wp) for t in scenario.tasks for k, wp in enumerate(t.waypoints_m)]
    points += [("landing", scenario.landing_m)] + [(b.name, b.position_m) for b in scenario.base_stations]
    for name, xyz in points:
        geo = to_geodetic(frame, [xyz])
        pm = ET.SubElement(doc, f"{{{KML_NS}}}Placemark")
        ET.SubElement(pm, f"{{{KML_NS}}}name").text = name
        point = ET.SubElement(pm, f"{{{KML_NS}}}Point")
        ET.SubElement(point, f"{{{KML_NS}}}altitudeMode").text = "absolute"
        ET.SubElement(point, f"{{{KML_NS}}}coordinates").text = \
            f"{geo.lon_deg[0]:.10f},{geo.lat_deg[0]:.10f},{geo.msl_m[0]:.4f}"
    return ET.tostring(kml, encoding="unicode", xml_declaration=True)


def read_kml_tracks(text: str) -> dict[str, tuple[list[str], np.ndarray]]:
    """vehicle -> (when strings, (n, 3) lon lat alt) of each gx:Track."""
    root = ET.fromstring(text)
    out = {}
    for pm in root.iter(f"{{{KML_NS}}}Placemark"):
        track = pm.find(f"{{{GX_NS}}}Track")
        if track is None:
            continue
        whens = [w.text for w in track.findall(f"{{{KML_NS}}}when")]
        coords = np.array([[float(v) for v in c.text.split()] for c in track.findall(f"{{{GX_NS}}}coord")])
        out[pm.find(f"{{{KML_NS}}}name").text] = (whens, coords)
    return out


def geojson_document(frame, scenario, trajectory: pd.DataFrame, buffers: pd.DataFrame, t0, run_id) -> dict:
    features = []
    stored = {(r.node, int(r.step)): float(r.stored_mbit) for r in buffers.itertuples()} if len(buffers) else {}
    for vehicle, rows in trajectory.sort_values("step").groupby("vehicle", sort=False):
        rows = flown_rows(rows)
        geo = to_geodetic(frame, rows[["x_m", "y_m", "z_m"]].to_numpy())
        coords = [[float(lon), float(lat), float(h)] for lat, lon, h in zip(geo.lat_deg, geo.lon_deg, geo.ellipsoid_m)]
        times = [iso(t0, t) for t in rows.t_s]
        features.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                         "properties": {"vehicle": vehicle, "times": times}})
        for c, t, r in zip(coords, times, rows.itertuples()):
            features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": c},
                             "properties": {"vehicle": vehicle, "t": t, "step": int(r.step), "sensing": bool(r.sensing),
                                            "stored_mbit": stored.get((vehicle, int(r.step)), 0.0)}})
    return {"type": "FeatureCollection", "features": features,
            "properties": {"run_id": run_id, "scenario": scenario.name, "height_reference": ELLIPSOID,
                           "geoid_undulation_m": frame.geoid_undulation_m, "geoid_model": frame.geoid_model}}
