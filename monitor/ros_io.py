"""The small interface the monitor scripts use to talk to the formation's ROS 2 graph.

Two backends implement it:

* ``RclpyBackend`` — a ROS 2 node (rclpy), for a machine with ROS 2 and the ``formation_msgs``
  interface package built by colcon (``source install/setup.bash``);
* ``CycloneBackend`` — Eclipse Cyclone DDS's Python binding directly, with the types of
  ``monitor/formation_idl.py`` and ROS 2's topic naming (``/a/b`` is DDS topic ``rt/a/b``),
  so it talks to rclpy/rclcpp/Rust nodes without any ROS installation.

Messages cross the interface as plain nested dicts/lists (``{"s": [1.0, 2.0, 1.0], ...}``,
``header.stamp`` as ``{"sec": .., "nanosec": ..}``), whatever the backend.

    io = open_backend("auto", node_name="formation_monitor")
    io.subscribe("/formation/state", "formation_msgs/msg/FormationState", QOS_DEFAULT, on_state)
    pub = io.publisher("/formation/maneuver_goal", "formation_msgs/msg/ManeuverGoal", QOS_DEFAULT)
    while ...: io.spin_once(0.1)          # callbacks run inside spin_once
    io.close()

Domain: ``$ROS_DOMAIN_ID`` (default 0) for both backends.
"""

import dataclasses
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
IDL_DIR = HERE  # formation_idl.py lives beside this file


# ------------------------------------------------------------------ QoS (the project's profiles)

@dataclasses.dataclass(frozen=True)
class QosSpec:
    """The QoS policies we use (everything else: ROS defaults)."""
    reliable: bool = True
    transient_local: bool = False
    depth: int = 10


#: reliable, volatile, keep-last 10 — the ROS default; /formation/state, maneuver_goal, mission.
QOS_DEFAULT = QosSpec(True, False, 10)
#: reliable, transient-local, keep-last 1 — what the planner's latched publishers use.
QOS_LATCHED = QosSpec(True, True, 1)
#: A subscription to a latched topic: transient-local (so the last sample is delivered on
#: joining) with a deeper reader history, so that status updates published back to back
#: (ACCEPTED then EXECUTING) are not overwritten before they are read. History depth is not a
#: matching criterion, so it matches a keep-last 1 writer.
QOS_LATCHED_READER = QosSpec(True, True, 10)


class BackendError(RuntimeError):
    pass


# ------------------------------------------------------------------ helpers

def domain_id() -> int:
    raw = os.environ.get("ROS_DOMAIN_ID", "") or "0"
    try:
        d = int(raw)
    except ValueError:
        raise BackendError(f"ROS_DOMAIN_ID={raw!r} is not an integer")
    if not 0 <= d <= 232:
        raise BackendError(f"ROS_DOMAIN_ID={d} is out of range 0..232")
    return d


def stamp_sec(msg: dict) -> float:
    """header.stamp of a message dict, in seconds (None without a header)."""
    try:
        st = msg["header"]["stamp"]
        return st["sec"] + st["nanosec"] * 1e-9
    except (KeyError, TypeError):
        return None


def rclpy_available() -> bool:
    try:
        import rclpy  # noqa: F401
        import formation_msgs.msg  # noqa: F401
    except ImportError:
        return False
    return True


def open_backend(name: str = "auto", node_name: str = "formation_monitor"):
    """``auto`` (rclpy when ``rclpy`` and ``formation_msgs`` import, else Cyclone DDS),
    ``rclpy`` or ``cyclonedds``. $FORMATION_MONITOR_BACKEND overrides ``auto``."""
    if name == "auto":
        name = os.environ.get("FORMATION_MONITOR_BACKEND", "") or "auto"
    if name == "auto":
        name = "rclpy" if rclpy_available() else "cyclonedds"
    if name == "rclpy":
        return RclpyBackend(node_name)
    if name == "cyclonedds":
        return CycloneBackend(node_name)
    raise BackendError(f"unknown backend {name!r} (auto, rclpy or cyclonedds)")


class Publisher:
    """What ``Backend.publisher`` returns."""

    def matched_count(self) -> int:
        raise NotImplementedError

    def publish(self, msg: dict) -> None:
        raise NotImplementedError

    def wait_for_acks(self, timeout: float) -> bool:
        """True when every matched reliable reader acknowledged what was published."""
        raise NotImplementedError


class Backend:
    name = "?"

    def subscribe(self, topic: str, type_name: str, qos: QosSpec, callback) -> None:
        """callback(msg_dict) runs inside spin_once."""
        raise NotImplementedError

    def publisher(self, topic: str, type_name: str, qos: QosSpec) -> Publisher:
        raise NotImplementedError

    def spin_once(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for data and run the callbacks of whatever arrived."""
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ------------------------------------------------------------------ Cyclone DDS

class _CyclonePublisher(Publisher):
    def __init__(self, writer, cls, from_dict):
        self._w, self._cls, self._from_dict = writer, cls, from_dict

    def matched_count(self):
        return self._w.get_publication_matched_status().current_count

    def publish(self, msg):
        self._w.write(self._from_dict(self._cls, msg))

    def wait_for_acks(self, timeout):
        from cyclonedds.util import duration
        return bool(self._w.wait_for_acks(duration(seconds=timeout)))


class CycloneBackend(Backend):
    name = "cyclonedds"

    def __init__(self, node_name="formation_monitor"):
        if IDL_DIR not in sys.path:
            sys.path.insert(0, IDL_DIR)
        try:
            from cyclonedds.domain import DomainParticipant
            import formation_idl
        except ImportError as e:
            raise BackendError(
                f"the cyclonedds backend needs the 'cyclonedds' Python package and "
                f"monitor/formation_idl.py ({e}); run tools/setup_python.sh and use .venv/bin/python")
        self._idl = formation_idl
        self._dp = DomainParticipant(domain_id())
        self._readers = []  # (reader, cls, callback)
        self._writers = []
        self._waitset = None

    def _cls(self, type_name):
        try:
            return self._idl.TYPES[type_name]
        except KeyError:
            raise BackendError(f"unknown message type {type_name!r}")

    @staticmethod
    def _qos(q: QosSpec):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.util import duration
        return Qos(
            Policy.Reliability.Reliable(duration(seconds=1)) if q.reliable else Policy.Reliability.BestEffort,
            Policy.Durability.TransientLocal if q.transient_local else Policy.Durability.Volatile,
            Policy.History.KeepLast(q.depth),
        )

    @staticmethod
    def dds_topic(topic: str) -> str:
        if not topic.startswith("/"):
            raise BackendError(f"topic {topic!r} must be absolute")
        return "rt" + topic

    def _topic(self, topic, cls, q):
        from cyclonedds.topic import Topic
        return Topic(self._dp, self.dds_topic(topic), cls, qos=q)

    def subscribe(self, topic, type_name, qos, callback):
        from cyclonedds.core import ReadCondition, ViewState, InstanceState, SampleState, WaitSet
        from cyclonedds.sub import DataReader
        cls = self._cls(type_name)
        q = self._qos(qos)
        reader = DataReader(self._dp, self._topic(topic, cls, q), qos=q)
        if self._waitset is None:
            self._waitset = WaitSet(self._dp)
        cond = ReadCondition(reader, SampleState.NotRead | ViewState.Any | InstanceState.Any)
        self._waitset.attach(cond)
        self._readers.append((reader, cls, callback, cond))

    def publisher(self, topic, type_name, qos):
        from cyclonedds.pub import DataWriter
        cls = self._cls(type_name)
        q = self._qos(qos)
        w = DataWriter(self._dp, self._topic(topic, cls, q), qos=q)
        self._writers.append(w)
        return _CyclonePublisher(w, cls, self._idl.from_dict)

    def spin_once(self, timeout):
        from cyclonedds.util import duration
        if not self._readers:
            time.sleep(max(0.0, timeout))
            return
        self._waitset.wait(duration(seconds=max(0.0, timeout)))
        for reader, cls, cb, _ in self._readers:
            for s in reader.take(N=64):
                if isinstance(s, cls):  # skip invalid samples (dispose/unregister notices)
                    cb(self._idl.to_dict(s))

    def close(self):
        # Entities are deleted with the participant when the objects go away.
        self._readers.clear()
        self._writers.clear()
        self._waitset = None
        self._dp = None


# ------------------------------------------------------------------ rclpy

def _ros_to_dict(msg):
    """An rclpy message to nested dicts/lists (numpy and array.array to lists)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: _ros_to_dict(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [_ros_to_dict(v) for v in msg]
    if hasattr(msg, "tolist"):  # numpy arrays and scalars, array.array
        return msg.tolist()
    return msg


_FLOAT_TYPES = {"float", "double"}
_INT_TYPES = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "byte", "char", "octet"}


def _ros_value(type_str, value, where):
    """One field value for an rclpy message field of rosidl type ``type_str`` (as given by
    ``get_fields_and_field_types()``: ``double``, ``double[3]``, ``sequence<pkg/Msg>``, ``pkg/Msg``...)."""
    base, seq = type_str, False
    if base.startswith("sequence<"):
        base, seq = base[len("sequence<"):].split(">", 1)[0].split(",", 1)[0], True
    elif base.endswith("]"):
        base, _, n = base[:-1].partition("[")
        seq = True
        if n and not n.startswith("<=") and isinstance(value, (list, tuple)) and len(value) != int(n):
            raise BackendError(f"{where}: needs exactly {n} values, got {len(value)}")
    if seq:
        if not isinstance(value, (list, tuple)):
            raise BackendError(f"{where}: expected a list, got {value!r}")
        return [_ros_value(base, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if "/" in base:
        return dict_to_ros(_ros_class(base), value, where)
    try:
        if base in _FLOAT_TYPES:
            return float(value)
        if base in _INT_TYPES:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError
            return int(value)
        if base == "boolean":
            if not isinstance(value, bool):
                raise ValueError
            return value
    except (TypeError, ValueError):
        raise BackendError(f"{where}: {value!r} is not a {base}") from None
    return value  # strings


def dict_to_ros(cls, d, where=None):
    """An rclpy message of class ``cls`` from nested dicts/lists (the generated classes'
    ``get_fields_and_field_types()``; what ``rosidl_runtime_py.set_message_fields`` does, which
    the Jazzy wheels do not ship). Unknown fields are an error naming them; missing ones keep
    their defaults."""
    where = where or cls.__name__
    if not isinstance(d, dict):
        raise BackendError(f"{where}: expected a mapping, got {d!r}")
    fields = cls.get_fields_and_field_types()
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise BackendError(f"{where}: no field(s) {unknown} (fields: {', '.join(fields)})")
    m = cls()
    for name, value in d.items():
        setattr(m, name, _ros_value(fields[name], value, f"{where}.{name}"))
    return m


class _RclpyPublisher(Publisher):
    def __init__(self, node, pub, cls):
        self._node, self._pub, self._cls = node, pub, cls

    def matched_count(self):
        return self._pub.get_subscription_count()

    def publish(self, msg):
        self._pub.publish(dict_to_ros(self._cls, msg))

    def wait_for_acks(self, timeout):
        from rclpy.duration import Duration
        try:
            return bool(self._pub.wait_for_all_acked(Duration(seconds=timeout)))
        except AttributeError:  # older rclpy
            time.sleep(min(timeout, 0.5))
            return True


def _ros_class(type_name):
    import importlib
    pkg, _, name = type_name.replace("/msg/", "/").partition("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as e:
        raise BackendError(f"cannot import message type {type_name!r} ({e}); build formation_msgs with colcon "
                           f"and source install/setup.bash")


class RclpyBackend(Backend):
    name = "rclpy"

    def __init__(self, node_name="formation_monitor"):
        import rclpy
        self._rclpy = rclpy
        if not rclpy.ok():
            rclpy.init(args=None)
            self._owns_context = True
        else:
            self._owns_context = False
        self._node = rclpy.create_node(node_name)

    @staticmethod
    def _qos(q: QosSpec):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=q.depth,
            reliability=ReliabilityPolicy.RELIABLE if q.reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if q.transient_local else DurabilityPolicy.VOLATILE,
        )

    def subscribe(self, topic, type_name, qos, callback):
        cls = _ros_class(type_name)
        self._node.create_subscription(cls, topic, lambda m: callback(_ros_to_dict(m)), self._qos(qos))

    def publisher(self, topic, type_name, qos):
        cls = _ros_class(type_name)
        return _RclpyPublisher(self._node, self._node.create_publisher(cls, topic, self._qos(qos)), cls)

    def spin_once(self, timeout):
        self._rclpy.spin_once(self._node, timeout_sec=max(0.0, timeout))

    def close(self):
        try:
            self._node.destroy_node()
        finally:
            if self._owns_context and self._rclpy.ok():
                self._rclpy.shutdown()


# ------------------------------------------------------------------ numbers in YAML/CLI

def parse_real(v) -> float:
    """A number, or a string like the formation config's angles: ``pi``, ``-pi/4``, ``3*pi/16``,
    ``0.25*pi``, ``a/b`` (same grammar as formation_core::config::parse_real)."""
    if isinstance(v, bool):
        raise ValueError(f"{v!r} is not a number")
    if isinstance(v, (int, float)):
        return float(v)
    if not isinstance(v, str):
        raise ValueError(f"{v!r} is not a number")
    t = v.strip().replace(" ", "")
    sign = 1.0
    if t.startswith(("-", "+")) and "pi" in t.lower():
        sign, t = (-1.0 if t[0] == "-" else 1.0), t[1:]
    low = t.lower()
    try:
        if "pi" in low:
            num, den = low, None
            if "/" in low:
                num, den = low.split("/", 1)
            if num == "pi":
                a = 1.0
            elif num.endswith("*pi"):
                a = float(num[:-3])
            else:
                raise ValueError
            b = float(den) if den is not None else 1.0
            return sign * a * math.pi / b
        if "/" in t:
            a, b = t.split("/", 1)
            return float(a) / float(b)
        return float(t)
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"{v!r} is not a number or an expression like \"3*pi/16\"") from None
