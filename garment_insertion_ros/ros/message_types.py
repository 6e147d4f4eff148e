"""Message classes from ROS type names ('sensor_msgs/msg/Image'), without rosidl_runtime_py."""
import importlib


class UnknownMessageType(LookupError):
    """The type name is malformed or its Python package/class is not installed."""


def message_class(type_name):
    """The generated Python class for a 'package/msg/Name' type name."""
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise UnknownMessageType(f"'{type_name}' is not a message type name of the form package/msg/Name")
    package, _, name = parts
    try:
        module = importlib.import_module(f'{package}.msg')
    except ImportError:
        raise UnknownMessageType(f"message type '{type_name}': Python package '{package}' is not "
                                 f'installed') from None
    cls = getattr(module, name, None)
    if cls is None:
        raise UnknownMessageType(f"message type '{type_name}': '{package}.msg' has no message '{name}'")
    return cls


def type_name_of(cls_or_msg):
    """'package/msg/Name' of a message class or instance."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    package = cls.__module__.split('.')[0]
    return f'{package}/msg/{cls.__name__}'
