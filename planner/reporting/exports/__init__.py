"""Exports of a run's plan into the formats real tools read: QGroundControl and Mission Planner
missions, KML and GeoJSON tracks, and DTN contact plans (ION, HDTN). Each states its vertical
reference (see :mod:`planner.reporting.exports.geo`)."""
