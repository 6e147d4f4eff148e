"""std_msgs/Header construction from the time stamps callers actually have."""
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

_NS_PER_S = 1_000_000_000


def to_time_msg(stamp=None):
    """A builtin_interfaces/Time from a Time message, an rclpy Time, integer nanoseconds or None (zero)."""
    if stamp is None:
        return Time()
    if isinstance(stamp, Time):
        return stamp
    if hasattr(stamp, 'to_msg'):  # rclpy.time.Time
        return stamp.to_msg()
    if isinstance(stamp, int):
        if stamp < 0:
            raise ValueError(f'stamp must be non-negative nanoseconds, got {stamp}')
        return Time(sec=stamp // _NS_PER_S, nanosec=stamp % _NS_PER_S)
    raise TypeError(f'stamp must be builtin_interfaces/Time, rclpy Time, int nanoseconds or None, '
                    f'got {type(stamp).__name__}')


def time_msg_to_ns(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * _NS_PER_S + stamp.nanosec


def make_header(frame_id='', stamp=None):
    return Header(frame_id=frame_id, stamp=to_time_msg(stamp))
