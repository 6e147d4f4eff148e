"""The Fast DDS profile the package's processes start with, and when they leave the middleware alone."""
from pathlib import Path

from garment_insertion_ros.ros.middleware import large_image_profile_environment


def test_the_shipped_profile_is_used_with_fast_dds_and_no_profile_of_the_users():
    for environ in ({}, {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}, {'RMW_IMPLEMENTATION': ''}):
        profile = Path(large_image_profile_environment(environ)['FASTRTPS_DEFAULT_PROFILES_FILE'])
        assert profile.is_file() and profile.name == 'fastdds_large_images.xml'
        assert '<segment_size>16777216</segment_size>' in profile.read_text()


def test_a_profile_of_the_users_or_another_middleware_is_left_alone():
    for environ in ({'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'}, {'FASTDDS_DEFAULT_PROFILES_FILE': 'x.xml'},
                    {'FASTRTPS_DEFAULT_PROFILES_FILE': ''}, {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}):
        assert large_image_profile_environment(environ) == {}
