# Defaults for bag_player_node (garment_insertion_ros/nodes/bag_player_node.py); override with
# --ros-args -p name:=value or another --params-file.
/**/bag_player:   # any namespace (--ros-args -r __ns:=/robot1)
  ros__parameters:
    bag: ''
    rate: 1.0
    loop: false
    topics: []
    publish_clock: false
    wait_for_subscribers_s: 0.0
    qos_profile_overrides_path: ''   # QoS per topic (ros2 bag play's override YAML); empty: recorded / defaults
    camera_pose_from_tf: []          # [BASE, CAMERA]: /camera/pose from the bag's /tf_static; empty: off
