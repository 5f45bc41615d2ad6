"""Cyclone DDS (Python) definitions of every message type of the formation system.

Import-only module, shared by the Python interop tests and the monitors:

    from formation_idl import ManeuverGoal, Header, Time, TYPES, from_dict

Each class is an ``IdlStruct`` whose typename is the DDS name ROS 2 uses
(``<package>::msg::dds_::<Name>_``), with the fields in ``.msg`` order and types
(CDR is positional), so that Cyclone DDS (and so rclpy over rmw_cyclonedds)
reads and writes the same bytes as the Rust nodes.

Written by hand from ``msgs/msg/*.msg`` and ``msgs/std_defs/*/*.msg`` (ROS 2
Jazzy), on purpose not generated: ``msgs/tests/cdr_python.rs`` checks them
byte for byte against the Rust types that ``msgs/build.rs`` generates.

Every field has a default (zeros, empty strings and lists, identity
quaternion), so ``Header()`` or ``Twist(linear=Vector3(x=1.0))`` work.
"""

import collections.abc
import dataclasses
import typing
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as types


def _f3():
    return [0.0, 0.0, 0.0]


def _f36():
    """A zero 6x6 covariance (row-major float64[36])."""
    return [0.0] * 36


def _n(cls):
    """default_factory for a nested struct field."""
    return field(default_factory=cls)


def _seq():
    return field(default_factory=list)


# ---------------------------------------------------------------- builtin_interfaces

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0

    @classmethod
    def from_sec(cls, s: float) -> "Time":
        """From seconds; nanosec is always in [0, 1e9) (-1.5 s is sec=-2, nanosec=5e8)."""
        import math
        whole = math.floor(s)
        nanos = round((s - whole) * 1e9)
        if nanos >= 1_000_000_000:
            whole, nanos = whole + 1, nanos - 1_000_000_000
        return cls(int(whole), int(nanos))

    def to_sec(self) -> float:
        return self.sec + self.nanosec * 1e-9


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


# ---------------------------------------------------------------- std_msgs

@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = _n(Time)
    frame_id: str = ""


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: types.float32 = 0.0
    g: types.float32 = 0.0
    b: types.float32 = 0.0
    a: types.float32 = 0.0


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: types.float64 = 0.0


# ---------------------------------------------------------------- geometry_msgs

@dataclass
class Pose2D(IdlStruct, typename="geometry_msgs::msg::dds_::Pose2D_"):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    theta: types.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0
    w: types.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = _n(Point)
    orientation: Quaternion = _n(Quaternion)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = _n(Vector3)
    angular: Vector3 = _n(Vector3)


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header = _n(Header)
    twist: Twist = _n(Twist)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = _n(Pose)
    covariance: types.array[types.float64, 36] = field(default_factory=_f36)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = _n(Twist)
    covariance: types.array[types.float64, 36] = field(default_factory=_f36)


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = _n(Vector3)
    rotation: Quaternion = _n(Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = _n(Header)
    child_frame_id: str = ""
    transform: Transform = _n(Transform)


# ---------------------------------------------------------------- nav_msgs

@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = _n(Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = _n(PoseWithCovariance)
    twist: TwistWithCovariance = _n(TwistWithCovariance)


# ---------------------------------------------------------------- rosgraph_msgs

@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = _n(Time)


# ---------------------------------------------------------------- tf2_msgs

@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: types.sequence[TransformStamped] = _seq()


# ---------------------------------------------------------------- sensor_msgs

@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = _n(Header)
    format: str = ""
    data: types.sequence[types.uint8] = _seq()


# ---------------------------------------------------------------- visualization_msgs

@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: types.float32 = 0.0
    v: types.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: types.sequence[types.uint8] = _seq()


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    ARROW = 0
    CUBE = 1
    SPHERE = 2
    CYLINDER = 3
    LINE_STRIP = 4
    LINE_LIST = 5
    CUBE_LIST = 6
    SPHERE_LIST = 7
    POINTS = 8
    TEXT_VIEW_FACING = 9
    MESH_RESOURCE = 10
    TRIANGLE_LIST = 11
    ARROW_STRIP = 12
    ADD = 0
    MODIFY = 0
    DELETE = 2
    DELETEALL = 3

    header: Header = _n(Header)
    ns: str = ""
    id: types.int32 = 0
    type: types.int32 = 0
    action: types.int32 = 0
    pose: Pose = _n(Pose)
    scale: Vector3 = _n(Vector3)
    color: ColorRGBA = _n(ColorRGBA)
    lifetime: Duration = _n(Duration)
    frame_locked: bool = False
    points: types.sequence[Point] = _seq()
    colors: types.sequence[ColorRGBA] = _seq()
    texture_resource: str = ""
    texture: CompressedImage = _n(CompressedImage)
    uv_coordinates: types.sequence[UVCoordinate] = _seq()
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = _n(MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: types.sequence[Marker] = _seq()


# ---------------------------------------------------------------- formation_msgs

@dataclass
class AgentPose(IdlStruct, typename="formation_msgs::msg::dds_::AgentPose_"):
    header: Header = _n(Header)
    agent_id: types.uint32 = 0
    step: types.uint64 = 0
    pose: Pose2D = _n(Pose2D)


@dataclass
class AgentStatus(IdlStruct, typename="formation_msgs::msg::dds_::AgentStatus_"):
    STATE_RUNNING = 0
    STATE_SAFE_STOP = 1
    STATE_JOINING = 2

    header: Header = _n(Header)
    agent_id: types.uint32 = 0
    epoch: types.uint32 = 0
    design_fingerprint: types.uint64 = 0
    state: types.uint8 = 0
    stale_inputs: types.sequence[types.uint32] = _seq()
    nominal_pose: types.sequence[types.float64] = _seq()
    late_commands: types.uint64 = 0


@dataclass
class AgentState(IdlStruct, typename="formation_msgs::msg::dds_::AgentState_"):
    id: types.uint32 = 0
    is_leader: bool = False
    pose: Pose2D = _n(Pose2D)
    target: Pose2D = _n(Pose2D)
    command: types.array[types.float64, 3] = field(default_factory=_f3)
    error: types.float64 = 0.0


@dataclass
class FormationDesign(IdlStruct, typename="formation_msgs::msg::dds_::FormationDesign_"):
    DECISION_SWITCH = 0
    DECISION_STOP = 1

    header: Header = _n(Header)
    decision: types.uint8 = 0
    epoch: types.uint32 = 0
    apply_tick: types.uint64 = 0
    design_fingerprint: types.uint64 = 0
    leaders: types.array[types.uint32, 2] = field(default_factory=lambda: [0, 0])
    lost: types.sequence[types.uint32] = _seq()
    lost_edges: types.sequence[types.uint32] = _seq()
    theta: types.float64 = 0.0
    theta_kept: bool = False
    members: types.sequence[types.uint32] = _seq()
    params: types.sequence[str] = _seq()
    notes: types.sequence[str] = _seq()
    reason: str = ""


@dataclass
class FormationState(IdlStruct, typename="formation_msgs::msg::dds_::FormationState_"):
    header: Header = _n(Header)
    step: types.uint64 = 0
    s: types.array[types.float64, 3] = field(default_factory=_f3)
    tau: types.array[types.float64, 3] = field(default_factory=_f3)
    agents: types.sequence[AgentState] = _seq()
    max_error: types.float64 = 0.0
    missed_commands: types.uint64 = 0


@dataclass
class ManeuverGoal(IdlStruct, typename="formation_msgs::msg::dds_::ManeuverGoal_"):
    s: types.array[types.float64, 3] = field(default_factory=_f3)
    tau: types.array[types.float64, 3] = field(default_factory=_f3)
    duration: types.float64 = 0.0


@dataclass
class ManeuverState(IdlStruct, typename="formation_msgs::msg::dds_::ManeuverState_"):
    header: Header = _n(Header)
    s: types.array[types.float64, 3] = field(default_factory=_f3)
    tau: types.array[types.float64, 3] = field(default_factory=_f3)
    s_dot: types.array[types.float64, 3] = field(default_factory=_f3)
    tau_dot: types.array[types.float64, 3] = field(default_factory=_f3)


@dataclass
class ManeuverWaypoint(IdlStruct, typename="formation_msgs::msg::dds_::ManeuverWaypoint_"):
    t: types.float64 = 0.0
    s: types.array[types.float64, 3] = field(default_factory=_f3)
    tau: types.array[types.float64, 3] = field(default_factory=_f3)


@dataclass
class Mission(IdlStruct, typename="formation_msgs::msg::dds_::Mission_"):
    interpolation: str = ""
    waypoints: types.sequence[ManeuverWaypoint] = _seq()


@dataclass
class Obstacle(IdlStruct, typename="formation_msgs::msg::dds_::Obstacle_"):
    name: str = ""
    x: types.sequence[types.float64] = _seq()
    y: types.sequence[types.float64] = _seq()


@dataclass
class ObstacleArray(IdlStruct, typename="formation_msgs::msg::dds_::ObstacleArray_"):
    header: Header = _n(Header)
    obstacles: types.sequence[Obstacle] = _seq()
    margin: types.float64 = 0.0


@dataclass
class PlannerStatus(IdlStruct, typename="formation_msgs::msg::dds_::PlannerStatus_"):
    STATUS_IDLE = 0
    STATUS_ACCEPTED = 1
    STATUS_EXECUTING = 2
    STATUS_DONE = 3
    STATUS_REJECTED = 4

    header: Header = _n(Header)
    status: types.uint8 = 0
    reason: str = ""
    s_goal: types.array[types.float64, 3] = field(default_factory=_f3)
    tau_goal: types.array[types.float64, 3] = field(default_factory=_f3)
    t_end: types.float64 = 0.0


@dataclass
class PlatformCommand(IdlStruct, typename="formation_msgs::msg::dds_::PlatformCommand_"):
    PLATFORM_SINGLE_INTEGRATOR = 0
    PLATFORM_OMNI = 1
    PLATFORM_DIFF_DRIVE_PAYLOAD = 2

    header: Header = _n(Header)
    twist: Twist = _n(Twist)
    payload_rate: types.float64 = 0.0
    platform: types.uint8 = 0
    scale: types.float64 = 0.0


@dataclass
class RelativeState(IdlStruct, typename="formation_msgs::msg::dds_::RelativeState_"):
    header: Header = _n(Header)
    observer_id: types.uint32 = 0
    target_id: types.uint32 = 0
    step: types.uint64 = 0
    pose: Pose2D = _n(Pose2D)
    twist: Twist = _n(Twist)


@dataclass
class RelativeStates(IdlStruct, typename="formation_msgs::msg::dds_::RelativeStates_"):
    header: Header = _n(Header)
    observer_id: types.uint32 = 0
    states: types.sequence[RelativeState] = _seq()


@dataclass
class SweepMessage(IdlStruct, typename="formation_msgs::msg::dds_::SweepMessage_"):
    KIND_BETA = 0
    KIND_VELOCITY = 1

    header: Header = _n(Header)
    sender_id: types.uint32 = 0
    step: types.uint64 = 0
    kind: types.uint8 = 0
    value: types.array[types.float64, 3] = field(default_factory=_f3)
    design_fingerprint: types.uint64 = 0


# ---------------------------------------------------------------- registry and helpers

#: ROS type name ("package/msg/Name") -> class, for every type above.
TYPES: dict[str, type] = {}
for _cls in list(globals().values()):
    if isinstance(_cls, type) and issubclass(_cls, IdlStruct) and _cls is not IdlStruct:
        _pkg, _, _rest = _cls.__idl_typename__.partition("::msg::dds_::")
        TYPES[f"{_pkg}/msg/{_rest.rstrip('_')}"] = _cls
del _cls, _pkg, _rest


def _convert(hint, value):
    origin = typing.get_origin(hint)
    if origin is typing.Annotated:
        base = typing.get_args(hint)[0]
        if typing.get_origin(base) in (list, collections.abc.Sequence):
            (elem,) = typing.get_args(base)
            return [_convert(elem, v) for v in value]
        return _convert(base, value)
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return from_dict(hint, value)
    if hint is float:
        return float(value)
    return value


def from_dict(cls, d: dict):
    """Builds an instance of ``cls`` from nested dicts/lists (e.g. parsed JSON or YAML).

    Missing fields take their defaults; unknown keys are an error."""
    if isinstance(d, cls):
        return d
    hints = typing.get_type_hints(cls, include_extras=True)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise KeyError(f"{cls.__name__}: unknown fields {sorted(unknown)}")
    return cls(**{k: _convert(hints[k], v) for k, v in d.items()})


def to_dict(obj) -> dict:
    """The inverse of ``from_dict`` (nested dicts and lists)."""
    return dataclasses.asdict(obj)
