# On-policy collection (garment-insertion collect-onpolicy --config this file; control/onpolicy.py).
# The cloth is drawn per episode from the same stiffness grid as materials.yaml, because the dressing
# scenes range from a thin cotton sleeve to a quilted jacket. The strain limit is higher than the
# generator's 15 %: the MPC stretches the opening around bodies further than random moves do, and those
# are the states this data set is for (the sleeve scene ends a trial at 25 %, the scarf at 90 %).
ring_variants:
  - {bending_stiffness: 5.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 5.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 5.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 15.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 500.0}
  - {bending_stiffness: 50.0, stretch_stiffness: 800.0}
  - {bending_stiffness: 150.0, stretch_stiffness: 250.0}
  - {bending_stiffness: 150.0, stretch_stiffness: 500.0}
sim:
  strain_limit: 0.3
explore: 0.2               # one move in five is a random safe candidate
horizontal_fraction: 0.5   # half the scenes turned like the hand scenes
