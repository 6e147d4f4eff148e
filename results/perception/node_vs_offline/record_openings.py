"""Perceived vs true openings by frame stamp over DDS: record_openings.py DOMAIN SECONDS OUT.npz"""
import sys, time, threading
import numpy as np
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from garment_insertion_ros.ros.runtime import SpinningNode
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.qos import sensor_data_qos

domain, seconds, out = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
perceived, truth, statuses = {}, {}, []
with SpinningNode('opening_recorder', domain_id=domain) as spinning:
    node = spinning.node
    node.create_subscription(PointCloud2, '/perception/opening_points',
                             lambda m: perceived.__setitem__(time_msg_to_ns(m.header.stamp), pointcloud2_to_xyz(m)), sensor_data_qos(depth=50))
    node.create_subscription(PointCloud2, '/sim/opening_points',
                             lambda m: truth.__setitem__(time_msg_to_ns(m.header.stamp), pointcloud2_to_xyz(m)), sensor_data_qos(depth=50))
    node.create_subscription(String, '/perception_node/status', lambda m: statuses.append(m.data), 50)
    node.create_subscription(String, '/mpc_node/status', lambda m: statuses.append('MPC ' + m.data), 50)
    end = time.time() + seconds
    while time.time() < end:
        time.sleep(1.0)
        if len(perceived) and any('"state": "done"' in s for s in statuses[-5:] if s.startswith('MPC')):
            break
stamps = sorted(set(perceived) & set(truth))
np.savez(out, stamps=np.array(stamps), perceived=np.array([perceived[s] for s in stamps]),
         truth=np.array([truth[s] for s in stamps]), statuses=np.array(statuses))
print('frames', len(stamps), 'perceived', len(perceived), 'truth', len(truth))
