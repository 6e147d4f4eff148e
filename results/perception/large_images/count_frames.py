import time, rclpy
from sensor_msgs.msg import Image
from garment_insertion_ros.ros.qos import sensor_data_qos
rclpy.init()
n = rclpy.create_node('counter')
c = {'rgb': 0, 'depth': 0}
n.create_subscription(Image, 'camera/color/image_raw', lambda m: c.__setitem__('rgb', c['rgb'] + 1), sensor_data_qos())
n.create_subscription(Image, 'camera/aligned_depth_to_color/image_raw', lambda m: c.__setitem__('depth', c['depth'] + 1), sensor_data_qos())
start = None
end = time.time() + 60
while time.time() < end:
    rclpy.spin_once(n, timeout_sec=0.05)
    if start is None and c['rgb']:
        start = time.time(); c0 = dict(c)
    if start and time.time() - start > 20:
        break
print('received in 20 s:', {k: c[k] - c0[k] for k in c})
