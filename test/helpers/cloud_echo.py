"""Child process for the cross-process test: decodes every PointCloud2 on /cloud_in with the package's
conversions, re-encodes it, and publishes it on /cloud_out (so the test sees both directions)."""
import sys

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from garment_insertion_ros.ros.pointcloud import pointcloud2_to_structured, structured_to_pointcloud2
from garment_insertion_ros.ros.qos import command_qos


def main():
    rclpy.init()
    node = Node('cloud_echo')
    publisher = node.create_publisher(PointCloud2, '/cloud_out', command_qos())

    def echo(msg):
        cloud = pointcloud2_to_structured(msg)
        publisher.publish(structured_to_pointcloud2(cloud, msg.header.frame_id, msg.header.stamp))
    node.create_subscription(PointCloud2, '/cloud_in', echo, command_qos())
    print('cloud_echo ready', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    return 0


if __name__ == '__main__':
    sys.exit(main())
