"""Scenario input and its checks: the schema (:mod:`.schema`), scenario files by name or path
(:mod:`.files`), geographic positions (:mod:`.geographic`) and GIS tasks (:mod:`.gis_import`) turned
into the ENU frame, what-if variants (:mod:`.variants`), and every check short of a solve: the terrain
a scenario is planned over (:mod:`.terrain_setup`), the TIN's triangle budget (:mod:`.tin_budget`),
clearance of the terrain (:mod:`.clearance`), all of them in order (:mod:`.checks`)."""
