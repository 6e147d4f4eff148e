# Perception algorithm parameters (paper Sec. VII-B), read by
# garment_insertion_ros.perception.PerceptionConfig.from_yaml(). Not a ros__parameters file.
# Units: metres, pixels, OpenCV HSV (H 0..179, S and V 0..255).
garment:
  # The sim's ring is red (0.85, 0.15, 0.1): a hue range that wraps around 0 (lower H > upper H), kept
  # off skin (H 6-17, S up to 160 on light to dark skin in the realistic frames).
  # Another garment: set these (perception_node parameters garment_hsv_lower / _upper) or learn them from
  # one frame with the node's ~/calibrate_garment service.
  hsv_lower: [172, 150, 40]
  hsv_upper: [6, 255, 255]
  extra_hsv_ranges: []      # [[lower, upper], ...]: the other colours of a striped or two-tone garment
  # Things that hold or cover the garment (the sim's yellow grippers): their pixels count as garment when
  # looking for the opening's contour (so a gripper does not cut the ring in two) but give no depth.
  occluder_hsv_ranges:
    - [[18, 120, 40], [35, 255, 255]]
  depth_range_m: [0.05, 5.0]   # the sensor's range; each frame gates the garment's depths within it:
  # with the grippers' positions, within gate_reach_ratio x their distance (at least gate_min_reach_m) of
  # their depths; without, the garment-coloured depths' median +- max(gate_min_halfwidth_m, gate_spread_mads
  # MADs); never farther than the captured body's farthest point + gate_body_margin_m. So the band's mixed
  # edge pixels carrying the floor's depth are not garment, without a per-scene range.
  gate_reach_ratio: 1.5
  gate_min_reach_m: 0.15
  gate_spread_mads: 5.0
  gate_min_halfwidth_m: 0.15
  gate_body_margin_m: 0.1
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
  min_line_pixels: 40       # no blob that big, but pieces of a thin line with this many pixels (a ring seen
                            # edge-on, partly behind the hand inside it): its centre line (ring_points)
  min_relative_area: 0.2
  min_hole_area_px: 12
  ring_fill_ratio: 0.5      # no visible hole: a blob filling less than this of its convex hull is a ring (use all
                            # its pixels, averaged per angular sector); a fuller blob gives its outer contour
  min_visible_hole_fraction: 0.75  # a hole contour with less of its pixels kept (the rest without depth or on the
                            # outline of the body in front of the inner edge) gives the ring's centre line instead
  depth_window_px: 2        # each contour pixel: median depth of +-2 pixels along the contour (see depth:)
  # Continuity around the ring (perception/continuity.py): a point more than max(outlier_min_m, outlier_ratio x
  # the median) from the median of its outlier_window neighbours either side is dropped; dropping more than
  # max_outlier_fraction refuses the frame (discontinuous). The ordered points: one or two spikes in a row
  # (spike_spacing_ratio spacings from their neighbours' midpoint) are re-interpolated, more refuse the frame.
  outlier_window: 4
  outlier_ratio: 5.0
  outlier_min_m: 0.025      # (the corners where the grippers pull the ring lie within this of their neighbours)
  max_outlier_fraction: 0.3
  spike_spacing_ratio: 2.0
  occlusion_margin_m: 0.01  # drop contour pixels next to something nearer than the garment by this much
  occlusion_window_px: 2    # (an occluder's outline, not the garment's edge); 0 disables
  voxel_size_m: 0.003
  outlier_neighbors: 8
  outlier_std_ratio: 2.0
  mls_radius_m: 0.02
  mls_order: 2
  mls_manifold: curve       # the opening is a 1-D curve; 'surface' is PCL's behaviour
  min_points: 12
  # With the grippers known: an opening passing farther than this from one of them is not the garment's (a twisted
  # ring whose projection crosses itself shows one lobe's hole, or two holes). The closed tour through the band's
  # 3-D points is taken instead when it passes nearer them (perception/band_tour.py: downsampled to tour_voxel_m,
  # contracted towards its centre line over tour_radius_m). 0: off.
  max_grasp_gap_m: 0.04     # untwisted, the gown and the jacket passed at most 12 mm from a gripper
  tour_voxel_m: 0.008
  tour_radius_m: 0.012
body:
  depth_range_m: [0.05, 2.0]
  num_points: 1024          # N_b; a planner grows its clearance by half its point spacing (perception/body.py sample_gap)
  depth_extent_m: 0.2        # beyond the deepest target: ears 0.13 m below the skull top, wrist 0.175 m behind the fingertips
  closing_px: 7             # fills dropped pixels and thin things (the band) crossing the silhouette
  depth_window_px: 3        # contour depth: median of +-3 pixels along the contour
  min_area_px: 50
  include_visible_surface: true   # the seen surface (the top of the head, the back of the hand) is body too
  exclude_margin_px: 2      # garment and gripper pixels grown by this are not body (their anti-aliased fringe)
  hidden_bridge_px: 31      # garment pixels enclosed by the body (a closing this wide) are the body behind it: the
                            # outline goes on under a band across the body, its depths interpolated along it
  clearance_margin_m: 0.005 # a planner keeping its clearance from this cloud adds this, and composes half its point
                            # spacing at right angles (perception/body.py clearance_margin): the surface may lie off
                            # and between the points
  gate_gap_m: 0.1           # the body is the nearest cluster of depths (off depth discontinuities) separated from
  gate_margin_m: 0.05       # the rest by an empty gap of gate_gap_m, its depths +- gate_margin_m; farther is the
                            # floor / wall and the mixed pixels in front of it
  carve_with_side_cameras: false  # true: the cameras beside the body (extra_cameras) carve the cloud at its capture
                            # and add the surface they see (perception/body_views.py; a 4.7x smaller error on the
                            # scarf's head, but the scarf inserted less often with it: results/perception/README.md)
  carve_tolerance_m: 0.01   # a point of the cloud whose ray such a camera measured this far beyond the nearest
  carve_edge_px: 2          # depth within carve_edge_px of its pixel is empty space and dropped
  carve_max_conflict: 0.02  # a side camera that sees through more of the surface the scene camera measured has
                            # a wrong pose or moment: the capture is refused (the node captures without it)
# Depth where a real camera is least to be trusted (perception/contour_depth.py): at depth discontinuities
# (neighbours differing by more than jump_m + jump_ratio * z) the camera returns mixed depths anywhere between
# the surfaces. A contour pixel's depth comes from the object's own pixels within window_radius_px: the mode
# of those not on a discontinuity (the depth with most others within tolerance_m), its own depth only where it
# agrees; then a continuity check along the contour.
depth:
  jump_m: 0.01
  jump_ratio: 0.02
  window_radius_px: 2
  tolerance_m: 0.015
