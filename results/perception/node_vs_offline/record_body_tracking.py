"""The tracked body clouds perception_node publishes during a demo, as rigid motions of the first (captured)
one: record_body_tracking.py DOMAIN SECONDS SCALE_M. Prints the per-cloud centroid shift (mm) and rotation
(deg), and the still thresholds of config/control.yaml in the same units (still_shift x SCALE_M)."""
import sys
import time

import numpy as np
import yaml
from sensor_msgs.msg import PointCloud2

from garment_insertion_ros.control.motion import _rotation_vector, rigid_fit
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import latched_qos
from garment_insertion_ros.ros.runtime import SpinningNode

domain, seconds, scale = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
clouds = []
with SpinningNode('body_tracking_recorder', domain_id=domain) as spinning:
    spinning.node.create_subscription(PointCloud2, '/perception/body_points',
                                      lambda m: clouds.append(pointcloud2_to_xyz(m).astype(np.float64)), latched_qos())
    time.sleep(seconds)
captured = clouds[0]
shifts, angles = [], []
for cloud in clouds[1:]:
    if cloud.shape != captured.shape:
        continue
    fit = rigid_fit(captured, cloud)
    shifts.append(np.linalg.norm(cloud.mean(axis=0) - captured.mean(axis=0)) * 1e3)
    angles.append(np.rad2deg(np.linalg.norm(_rotation_vector(fit[:3, :3]))))
motion = yaml.safe_load(open('config/control.yaml'))['motion']
shifts, angles = np.array(shifts), np.array(angles)
print(f'{len(clouds)} clouds; shift mm median {np.median(shifts):.2f} p90 {np.percentile(shifts, 90):.2f} '
      f'p99 {np.percentile(shifts, 99):.2f} max {shifts.max():.2f} (still_shift {motion["still_shift"] * scale * 1e3:.2f}); '
      f'angle deg median {np.median(angles):.3f} p90 {np.percentile(angles, 90):.3f} p99 {np.percentile(angles, 99):.3f} '
      f'max {angles.max():.3f} (still_angle_deg {motion["still_angle_deg"]})')
