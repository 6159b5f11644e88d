"""The radio loop's policy (Section 4.1 in [GJ]): a plan's links over the terrain and the tightening
they call for (:mod:`.plan_links`), the R_con rules (:mod:`.tightening`), and when the loop stops
(:mod:`.stopping`)."""
