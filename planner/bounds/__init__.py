"""Lower bounds from relaxations of the model, valid where their assumptions hold: on the mission time
eta (:mod:`.mission`), on the turns' cost J_acc (:mod:`.turns`), and the least height a leg can fly at
over the terrain (:mod:`.leg_floor`)."""
