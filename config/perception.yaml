# Perception algorithm parameters (paper Sec. VII-B), read by
# garment_insertion_ros.perception.PerceptionConfig.from_yaml(). Not a ros__parameters file.
# Units: metres, pixels, OpenCV HSV (H 0..179, S and V 0..255).
garment:
  # The sim's ring is red (0.85, 0.15, 0.1): a hue range that wraps around 0 (lower H > upper H).
  hsv_lower: [170, 120, 40]
  hsv_upper: [10, 255, 255]
  # Things that hold or cover the garment (the sim's yellow grippers): their pixels count as garment when
  # looking for the opening's contour (so a gripper does not cut the ring in two) but give no depth.
  occluder_hsv_ranges:
    - [[18, 120, 40], [35, 255, 255]]
  depth_range_m: [0.05, 5.0]
  closing_px: 3             # closing of the garment mask itself (single-pixel noise)
  roi_margin_px: 40         # the opening is searched in the garment's bounding box grown by this (grippers, gaps)
opening:
  num_points: 32            # N_o, the sim ring's column count
  # midline: mean of the ordered hole contour and outer contour = the middle of the cloth band, which is
  # what the sim calls the opening (mean over the band rows); inner: the hole contour alone (the paper)
  contour: midline
  # Closings of the mask the contours are searched in, tried in turn until the garment is one blob: they
  # bridge stretches of the band seen edge-on, which render as nothing and break the ring into arcs.
  bridge_gaps_px: [7, 15, 25]
  # If no closing leaves a hole: dilations tried in turn until the garment is one blob with one hole, its
  # contours then mapped back to the nearest garment pixels. A ring seen along its axis (the hand scenes'
  # camera) is a line about a pixel thin with breaks of a few pixels, which a closing cannot bridge.
  bridge_line_gaps_px: [3, 5, 7, 9, 11, 15, 21]
  min_contour_area_px: 30
  min_relative_area: 0.2
  min_hole_area_px: 12
  ring_fill_ratio: 0.5      # no visible hole: a blob filling less than this of its convex hull is a ring (use all
                            # its pixels, averaged per angular sector); a fuller blob gives its outer contour
  min_visible_hole_fraction: 0.75  # a hole contour with less of its pixels kept (the rest without depth or on the
                            # outline of the body in front of the inner edge) gives the ring's centre line instead
  depth_window_px: 2        # each contour pixel: median depth of +-2 pixels along the contour
  occlusion_margin_m: 0.01  # drop contour pixels next to something nearer than the garment by this much
  occlusion_window_px: 2    # (an occluder's outline, not the garment's edge); 0 disables
  voxel_size_m: 0.003
  outlier_neighbors: 8
  outlier_std_ratio: 2.0
  mls_radius_m: 0.02
  mls_order: 2
  mls_manifold: curve       # the opening is a 1-D curve; 'surface' is PCL's behaviour
  min_points: 12
body:
  depth_range_m: [0.05, 2.0]
  num_points: 256           # N_b
  depth_extent_m: 0.2        # beyond the deepest target: ears 0.13 m below the skull top, wrist 0.175 m behind the fingertips
  closing_px: 7             # fills dropped pixels and thin things (the band) crossing the silhouette
  depth_window_px: 3        # contour depth: median of +-3 pixels along the contour
  min_area_px: 50
  include_visible_surface: false
