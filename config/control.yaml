# Controller, command-guard and success-rule parameters (garment_insertion_ros.control).
# Lengths are in normalised units (opening radius = 1); each controller multiplies them by its task's
# `scale` (the real opening radius in the units of the clouds), so the same file serves the simulator
# (normalised) and the robot (metres). Costs are computed in normalised units too.

mpc:                      # Sec. VI: random shooting, C = C_prog + w * C_cov (eqs. 5-8)
  n_candidates: 512       # random bimanual actions per decision: on the tuning seeds 1000 + 2000, 512 inserted
                          # 69/80 against 62/80 with 128, and 1024 no more (results/control/README.md);
                          # mpc_node draws the same by default
  delta: 0.3              # fixed step length of each gripper (paper: 0.3 for a 1 m ring)
  cost_weight: 5.0        # w in eq. 5, the best of 2, 5 and 10 on the tuning seeds (results/control/README.md)
  horizon: 1              # prediction steps, 1 or 2: one as in the paper; two inserted fewer sleeves on the
                          # tuning seeds (results/control/README.md)
  horizon_branches: 16    # horizon 2: the cheapest first steps that get a second step
  second_step_candidates: 64   # horizon 2: random second steps per branch
  cross_section_samples: 300
  # Garment-aware stretch check (control/mpc.py), for tasks that name a garment's permitted strain:
  strain_gain: 2.0        # the cloth's largest edge strain per unit of half stretch of the opening: the slope of
                          # the simulator's strain on the observed half stretch over 446 MPC moves (sleeves, scarves,
                          # gowns; about 2, as the band's diagonal edges stretch more than its centre line)
  stretch_reject_fraction: 0.7   # candidates predicted past this fraction of the permitted strain are dropped
  relief_share: 0.1       # when every candidate is past it: only this share, the least stretching, remain
  # Options for the sleeve, off: cem with the tightness term inserted more sleeves on the tuning seeds but fewer
  # garments in all on Table I's seeds, so the paper's random shooting stays (results/control/README.md)
  margin_weight: 0.0      # w_t of the tightness term (costs.tightness_cost; 0: off) ...
  margin: 0.3             # ... which counts outline points of the cross-section closer than this to the opening
  optimiser: random       # random (the paper's random shooting) or cem (cross-entropy method over the same
  cem_rounds: 3           # number of candidates in cem_rounds rounds, each around the cem_elite share of
  cem_elite: 0.1          # the cheapest so far, directions drawn with at least cem_min_std spread)
  cem_min_std: 0.1

mpc_centroid:             # Sec. VII-B baseline: coverage term replaced by the centroid distance
  n_candidates: 512       # as the MPC's, so the two costs are compared on the same candidates
  delta: 0.3
  cost_weight: 2.5        # weight of the centroid distance, chosen like the MPC's w (seed 1000):
                          # 1 / 2.5 / 5 -> 19 / 20 / 20 of 40 trials (5: two scarf blow-ups)
  horizon: 1
  cross_section_samples: 300

visual_feedback:          # Sec. VII-B baseline after [12]: align, then a straight line to the goal depth
  delta: 0.3              # step length per decision
  gain: 2.0               # in-plane step = gain * (1 - coverage) * (mean of uncovered body points - opening centroid), <= delta
  depth_overshoot: 0.2    # grippers go this far past the target depth
  cross_section_samples: 300
  coverage_threshold:     # per task (the paper tuned it per scenario); `default` for other scenes
    default: 0.9
    gown_head: 0.85
    scarf_head: 0.6       # the scarf is smaller than the head: full coverage is out of reach
    sleeve_hand: 0.75
    jacket_hand: 0.9
    # the body families (sim/families.py), by garment as in the scenes above
    head_gown: 0.85
    head_scarf: 0.6
    hand_sleeve: 0.75
    forearm_sleeve: 0.75

guard:                    # issue 7 command guard; the MPC's candidate filter applies the same rules
  delta_max: 0.35         # max motion of each gripper per command (>= every controller's delta)
  clearance: 0.15         # min distance from each gripper (and its straight path) to the body cloud
  gripper_distance_min: 0.8   # without a garment in the task (no permitted strain): this fixed range
  gripper_distance_max: 2.4   # the grasped points are 2 apart on the relaxed ring
  # With a garment the range follows from it (control/context.guard_config_for): at most rest diameter x
  # (1 + permitted strain), at least this share of the rest diameter
  garment_distance_min: 0.4
  workspace_box: null     # [[xmin, ymin, zmin], [xmax, ymax, zmax]] in cloud units; set it on a robot
  workspace_margin: 3.0   # without a box: the body's bounding box grown by this margin

motion:                   # a person who moves (control/motion.py); speeds in opening radii per second
  max_body_speed: 0.4     # faster (5 cm/s for the gown's 0.13 m radius): hold, no new motion
  resume_speed: 0.25      # the body counts as still below this speed ...
  still_time_s: 0.3       # ... for this long; then planning resumes
  withdraw_speed: 0.15    # away from the opening along the task axis faster than this: back the opening out
  reaction_time_s: 0.5    # the clearance grows by the body's fastest point speed x this (a planning cycle
                          # plus one command's execution)
  retreat_step: 0.3       # one back-out or follow move goes at most this far (<= guard.delta_max)
  follow_max: 1.5         # holding for a moving body with the garment on it, the grippers follow the body up to
                          # this far (20 cm for the gown), so the person does not drag the garment; 0: hold still
  follow_min_step: 0.03   # a follow move shorter than this is not sent (perception's registration jitter)
  max_hold_s: 20.0        # a body that keeps moving this long ends the episode (body_moving)
  still_shift: 0.03       # a tracked body shifted less than this (4 mm on the gown) ...
  still_angle_deg: 1.5    # ... and turned less than this has not moved: perception's registration jitter
  speed_floor: 0.1        # a body speed under this (1.3 cm/s on the gown) counts as still (the same jitter)
  wait_s: 0.1             # closed-loop evaluation: simulated time that passes per wait

success:                  # control/success.py
  coverage_threshold: 0.95   # share of the body's cross-section at the target level enclosed by the opening
  depth_tolerance: 0.25      # opening points count as at the target depth within this distance above it
  depth_quantile: 0.1        # this quantile of the opening's point depths must have reached the target
  slice_thickness: 0.3       # body band just above the target depth whose cross-section must be enclosed
  contact_distance: 0.12     # opening points this close to the body count as touching it
  perceived_depth_margin: 0.0    # from a camera's observations the planner wants the opening this much deeper
                                 # before it calls it a success (0: the ground truth's rule; a margin made the
                                 # gown push on past success into its strain limit: results/perception)
  perceived_coverage_margin: 0.0   # and this much more of the cross-section enclosed (0.03 saved a sleeve and
                                   # made the gown push on into its strain limit twice: results/perception)
  perceived_opening_inset: 0.04    # and only the cross-section this far inside the perceived opening counts as
                                   # enclosed (a camera's ring may lie that far outside the true one): a snug
                                   # sleeve needs room round the wrist, a loose gown loses little
                                   # (results/perception/README.md, "an inset for a perceived opening")

evaluation:
  max_consecutive_holds: 5   # a controller that holds this many decisions in a row ends its trial
  max_lost_frames: 5         # perception refusing this many camera frames in a row after the first, while the
                             # planner needs an opening, ends the trial as perception_lost
  still_body_clearance: true # with perception, the clearance mpc_node adds for a tracked body that counts as
                             # still (control/still_body.py); false for a stack run without body tracking
