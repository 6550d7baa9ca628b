# The under-ice scenario's canopy (params/scenarios/under-ice.yaml; format in sitl/ice.py): first-year
# level ice 1.5 m thick drafted, a launch hole at the origin, a lead off to the east, and pressure
# ridges across the 400 m transect to the north. Keels of first-year ridges reach 5-15 m (the
# range Arctic surveys report; one here at 13 m, inside the flown depth's standoff).
draft_m 1.5
hole 0 0 15                       # the launch hole, 30 m across
lead -100 120 500 160 25          # a refrozen-edge lead, east of the track
ridge 80 -60 80 60 6 20
ridge 170 -80 175 80 9 25
ridge 260 -60 255 60 13 30
ridge 350 -50 350 50 7 20
transponder 0 0 2                 # the homing transponder, hung 2 m down in the hole
