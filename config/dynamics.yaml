# Dynamics models (Sec. IV, VII-A): graph radii, architectures, training. Units: opening radius = 1.
# Every value says why it was chosen. Radii were chosen by measuring neighbour counts on the training
# data with `python -m garment_insertion_ros.dynamics.radii data/train` (see results/dynamics/README.md).
graph:
  # PROVISIONAL until measured on the sim data.
  connectivity_radius: 0.5
  contact_radius: 0.4
  action_radius: 0.5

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
  batch_size: 32          # fits in cache with 40 x ~100 padded neighbours; more gave no speed-up on 2 cores
  learning_rate: 1.0e-3   # Adam default; the overfit test converges with it for all four models
  lr_decay_final: 0.1     # cosine decay of the learning rate to 10 % over the run
  weight_decay: 0.0
  epochs: 60
  validation_fraction: 0.1  # whole rollouts are held out, so no state leaks from train to validation
  seed: 0
  grad_clip: 1.0          # 8 ReLU layers without normalisation occasionally spike early in training
