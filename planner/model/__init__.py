"""The MILP of Section 3 in [GJ]: its data and big-M values (:mod:`.data`), the polytope directions
(:mod:`.directions`), the constraint groups (:mod:`.constraints`) built in a listed order
(:mod:`.build`), the HiGHS session that solves it (:mod:`.highs`), on the clock of its time limit
(:mod:`.clock`), the plan tables read from a solution (:mod:`.solution`), and the diagnosis of an
infeasible model (:mod:`.diagnose`)."""
