"""The middleware settings the package's processes start with: a Fast DDS profile for camera-sized samples.

With Fast DDS's defaults (a 512 KB shared-memory segment), a best-effort image of about a megabyte (640 x 480
colour or depth) does not fit the segment and goes over UDP in fragments; on a 2-core machine a subscriber in
another process received 3 of 200 such frames (results/perception/README.md, "the scenes' camera at 640 x
480"). ``config/fastdds_large_images.xml`` gives every participant a 16 MB segment (200 of 200 received).

A profile the user chose always wins: this sets FASTRTPS_DEFAULT_PROFILES_FILE only while neither it nor
FASTDDS_DEFAULT_PROFILES_FILE is set (set either to an empty string to keep Fast DDS's defaults), and only
for Fast DDS (the default RMW, or RMW_IMPLEMENTATION=rmw_fastrtps_*). It has to run before the process
creates its first DDS participant (``rclpy.init``): Fast DDS reads the variable once.
"""
import os

from garment_insertion_ros.ros.paths import package_file

PROFILE_FILE = 'config/fastdds_large_images.xml'
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def uses_fast_dds(environ):
    """True when the RMW is Fast DDS: RMW_IMPLEMENTATION unset or empty (Jazzy's default) or rmw_fastrtps_*."""
    return environ.get('RMW_IMPLEMENTATION', '').strip() in ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def large_image_profile_environment(environ=None):
    """``{'FASTRTPS_DEFAULT_PROFILES_FILE': path}`` to add to ``environ`` (os.environ by default), or {} when
    the user chose a profile (or none, with an empty value) or another middleware."""
    environ = os.environ if environ is None else environ
    if not uses_fast_dds(environ) or any(name in environ for name in PROFILE_VARIABLES):
        return {}
    return {'FASTRTPS_DEFAULT_PROFILES_FILE': str(package_file(PROFILE_FILE))}


def use_large_image_profile():
    """Put the shipped profile into this process's environment (and so its children's) where
    ``large_image_profile_environment`` allows; returns the profile in use, or None for the middleware's own."""
    os.environ.update(large_image_profile_environment())
    return os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') or os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE') or None
