# Generator overrides for the "wide" training set (garment-insertion generate --config this file).
# The default set keeps the grippers 1.2-1.95 apart and ends a rollout past 15 % edge strain, but the
# command guard lets the MPC hold them 0.8-2.4 apart (config/control.yaml) and the scenes allow 25 %
# (sleeve, jacket) to 90 % (scarf) strain before a move fails. In the closed loop the MPC holds the
# sleeve 2.3-2.35 apart, where the default set has no data. This set covers the guard's whole range and
# keeps stretched states up to 30 % strain. Everything else is the default GeneratorConfig.
gripper_separation: [0.8, 2.4]
sim:
  strain_limit: 0.3
