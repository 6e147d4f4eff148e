# Dynamics models (Sec. IV, VII-A): graph radii, architectures, training. Units: opening radius = 1.
# Every value says why it was chosen. Radii were chosen by measuring neighbour counts on the training
# data with `python -m garment_insertion_ros.dynamics.radii data/train` (see results/dynamics/README.md).
graph:
  # Measured on 500 tuples of data/train (N_o = 32, N_b = 512; ring spacing at rest 0.196, body point
  # spacing 0.111).
  # 0.5: 4 opening neighbours per point at rest (2 each side; the 3rd neighbour is 0.58 away), still 4 at
  # the 15 % strain the sim tolerates, and folds bring non-adjacent points in (mean 4.01, not 4.00).
  connectivity_radius: 0.5
  # 0.3 (= one action step delta): touching opening points see 12 body points on average (p10 3) at the
  # training density and ~4 at the MPC's 200-point clouds; contacts an action is about to make are
  # already in the graph. 87 % of tuples have contact, 26 % of opening points touch; connected body
  # points M: mean 47, p90 96 (what the fast path pays for). 0.2 left p10 = 1 neighbour; 0.4 doubles M.
  contact_radius: 0.3
  # ARGCN-3REL / LG-DEC only: the post-action gripper is exactly delta = 0.3 from its grasped point, so
  # 0.4 always reaches it plus 3-5 ring neighbours (mean 3.8 points per gripper, p10 3).
  action_radius: 0.4

models:
  argcn:
    latent: 64            # paper: latent space size 64
    layers: 8             # paper: L = 8
    heads: 4              # paper: K = 4, d_k = 64 / 4 = 16
    # eq. 4 smoothing (see dynamics/attention.py): 1e-3 is << typical scores (0.1-10) so it changes
    # weights by < 1e-3 relative, yet makes an all-zero-score receiver uniform and continuous.
    attention_epsilon: 1.0e-3
  argcn3rel:              # same network as ARGCN; the action is the third relation (gripper -> opening)
    latent: 64
    layers: 8
    heads: 4
    attention_epsilon: 1.0e-3
  lgdec:                  # same depth/width as ARGCN so only the aggregation differs
    latent: 64
    layers: 8
  pointnet:
    # per-point MLP widths of each branch (PointNet seg. uses 64-128-1024; 256 keeps the parameter
    # count, ~170k, equal to ARGCN's so the comparison is about structure, not size)
    point_channels: [64, 128, 256]
    head_channels: [128, 64]

training:
  # 32 tuples, batched by similar graph size (connected body points): padding halves the cost compared
  # with random batches (427 vs 224 tuples/s for ARGCN on one core)
  batch_size: 32
  # Adam; on 1000 training tuples, 12 epochs, ARGCN validation MSE 8.2e-3 with 1e-3 vs 9.1e-3 with 3e-3
  # (the no-motion prediction scores 2.3e-2)
  learning_rate: 1.0e-3
  lr_decay_final: 0.1     # cosine decay of the learning rate to 10 % over the run
  weight_decay: 0.0
  epochs: 40              # what fits the time on 2 shared cores; the validation loss is still falling
  validation_fraction: 0.1  # whole rollouts are held out, so no state leaks from train to validation
  seed: 0
  grad_clip: 1.0          # safety net, not tuned: 8 ReLU layers without normalisation or residuals
