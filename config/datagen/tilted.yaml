# Generator overrides for the tilted training set (garment-insertion generate --config this file).
# Each rollout turns the whole scene (body, ring, action bias) by up to 90 degrees about a random
# horizontal axis while gravity stays vertical, so the model also learns openings that hang sideways,
# as in the hand scenes (upright ring, horizontal arm). Everything else is the default GeneratorConfig.
scene_tilt_max: 1.5708
