#!/usr/bin/env python3
"""An independent DDS participant (Cyclone DDS, Python) that looks at our nodes as ROS 2 tools do.

Used by formation_node/tests/graph_params.rs. One JSON object per line on stdout; exit 0 = done,
1 = timeout or failure (a JSON line with "error" says why), 2 = usage.

Modes:
  graph   --nodes /a/n1 /b/n2 [--topic rt/clock --min-readers R --min-writers W] [--settle S]
          Reads ros_discovery_info (which reader/writer GIDs each ROS node owns) and the DDS
          built-in DCPSPublication / DCPSSubscription topics (every endpoint: GUID, topic, type,
          participant), until every listed node is known, every GID of theirs is resolved and the
          topic has at least R readers and W writers; then keeps reading S more seconds (default 1)
          and prints {"event": "graph", "nodes": {fqn: {"readers": [...], "writers": [...]}},
          "endpoints": [{"kind", "guid", "topic", "type", "participant"}...], "probe": GUID}
          (the probe's own endpoints left out).
  params  --node /ns/name --calls JSON
          Calls the node's rcl_interfaces parameter services, like `ros2 param list/get/set`:
          JSON is a list of calls, each {"srv": "list"} | {"srv": "get", "names": [...]} |
          {"srv": "get_types", "names": [...]} | {"srv": "describe", "names": [...]} |
          {"srv": "set" | "set_atomically", "params": {"name": value, ...}} (value: bool, int,
          float, str, or a list of one of those). Prints one {"event": "reply", "srv", "reply"}
          per call. The request carries no header (the services use ros2-client's "Enhanced"
          mapping, as rmw_fastrtps: the request id travels in RTPS inline QoS, which this client
          does not set; the server then answers with the request's own sample identity).

Domain: $ROS_DOMAIN_ID (default 0). Run it inside launch_scripts/netns.sh.
"""

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "tests", "python"))

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription  # noqa: E402
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
import cyclonedds.idl.types as types  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from interop_peer import ParticipantEntitiesInfo  # noqa: E402

T0 = time.monotonic()


def emit(**kw):
    kw.setdefault("t", round(time.monotonic() - T0, 4))
    print(json.dumps(kw), flush=True)


# ------------------------------------------------------------------ rcl_interfaces (Jazzy IDL order)

@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: types.uint8 = 0
    bool_value: bool = False
    integer_value: types.int64 = 0
    double_value: types.float64 = 0.0
    string_value: str = ""
    byte_array_value: types.sequence[types.uint8] = field(default_factory=list)
    bool_array_value: types.sequence[bool] = field(default_factory=list)
    integer_array_value: types.sequence[types.int64] = field(default_factory=list)
    double_array_value: types.sequence[types.float64] = field(default_factory=list)
    string_array_value: types.sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: types.sequence[str] = field(default_factory=list)
    prefixes: types.sequence[str] = field(default_factory=list)


@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: types.float64 = 0.0
    to_value: types.float64 = 0.0
    step: types.float64 = 0.0


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: types.int64 = 0
    to_value: types.int64 = 0
    step: types.uint64 = 0


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: types.uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: types.sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: types.sequence[IntegerRange, 1] = field(default_factory=list)


@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: types.sequence[str] = field(default_factory=list)


@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: types.sequence[ParameterValue] = field(default_factory=list)


@dataclass
class GetParameterTypesRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Request_"):
    names: types.sequence[str] = field(default_factory=list)


@dataclass
class GetParameterTypesResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Response_"):
    parameter_types: types.sequence[types.uint8] = field(default_factory=list)  # `types` in the .srv


@dataclass
class DescribeParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    names: types.sequence[str] = field(default_factory=list)


@dataclass
class DescribeParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    descriptors: types.sequence[ParameterDescriptor] = field(default_factory=list)


@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    prefixes: types.sequence[str] = field(default_factory=list)
    depth: types.uint64 = 0


@dataclass
class ListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    result: ListParametersResult = field(default_factory=ListParametersResult)


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: types.sequence[Parameter] = field(default_factory=list)


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: types.sequence[SetParametersResult] = field(default_factory=list)


@dataclass
class SetParametersAtomicallyRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Request_"):
    parameters: types.sequence[Parameter] = field(default_factory=list)


@dataclass
class SetParametersAtomicallyResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Response_"):
    result: SetParametersResult = field(default_factory=SetParametersResult)


SERVICES = {
    # srv: (service base name, request type, response type)
    "get": ("get_parameters", GetParametersRequest, GetParametersResponse),
    "get_types": ("get_parameter_types", GetParameterTypesRequest, GetParameterTypesResponse),
    "describe": ("describe_parameters", DescribeParametersRequest, DescribeParametersResponse),
    "list": ("list_parameters", ListParametersRequest, ListParametersResponse),
    "set": ("set_parameters", SetParametersRequest, SetParametersResponse),
    "set_atomically": ("set_parameters_atomically", SetParametersAtomicallyRequest, SetParametersAtomicallyResponse),
}

# rcl_interfaces/msg/ParameterType
NOT_SET, BOOL, INTEGER, DOUBLE, STRING, BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = range(10)


def to_value(v):
    if isinstance(v, bool):
        return ParameterValue(type=BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=DOUBLE, double_value=v)
    if isinstance(v, str):
        return ParameterValue(type=STRING, string_value=v)
    if isinstance(v, list) and v and all(isinstance(x, bool) for x in v):
        return ParameterValue(type=BOOL_ARRAY, bool_array_value=v)
    if isinstance(v, list) and v and all(isinstance(x, int) for x in v):
        return ParameterValue(type=INTEGER_ARRAY, integer_array_value=v)
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) for x in v):
        return ParameterValue(type=DOUBLE_ARRAY, double_array_value=[float(x) for x in v])
    if isinstance(v, list) and all(isinstance(x, str) for x in v):
        return ParameterValue(type=STRING_ARRAY, string_array_value=v)
    raise ValueError(f"unsupported parameter value {v!r}")


def from_value(p):
    """ParameterValue -> plain JSON value, as `ros2 param get` would print it (None = not set)."""
    return {
        NOT_SET: None,
        BOOL: p.bool_value,
        INTEGER: p.integer_value,
        DOUBLE: p.double_value,
        STRING: p.string_value,
        BYTE_ARRAY: list(p.byte_array_value),
        BOOL_ARRAY: list(p.bool_array_value),
        INTEGER_ARRAY: list(p.integer_array_value),
        DOUBLE_ARRAY: list(p.double_array_value),
        STRING_ARRAY: list(p.string_array_value),
    }.get(p.type, f"<bad type {p.type}>")


def service_qos():
    # as rclpy's services (rmw_qos_profile_services_default): reliable, volatile, keep-last 10
    return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(10))


class ServiceClient:
    def __init__(self, dp, node, base, req_t, resp_t):
        q = service_qos()
        self.name = f"{node}/{base}"
        self.w = DataWriter(dp, Topic(dp, f"rq{node}/{base}Request", req_t, qos=q), qos=q)
        self.r = DataReader(dp, Topic(dp, f"rr{node}/{base}Reply", resp_t, qos=q), qos=q)
        self.resp_t = resp_t

    def wait_matched(self, deadline):
        while self.w.get_publication_matched_status().current_count == 0 or self.r.get_subscription_matched_status().current_count == 0:
            if time.monotonic() > deadline:
                raise TimeoutError(f"service {self.name} not matched (is the server there?)")
            time.sleep(0.01)

    def call(self, req, deadline, retry_s=2.0):
        """Send req until a reply arrives (a reply writer may not have matched our reader yet when it answers)."""
        self.wait_matched(deadline)
        while time.monotonic() < deadline:
            self.w.write(req)
            until = min(deadline, time.monotonic() + retry_s)
            while time.monotonic() < until:
                for s in self.r.take(N=8):
                    if isinstance(s, self.resp_t):
                        # drop late answers to earlier attempts before the next call
                        time.sleep(0.2)
                        self.r.take(N=64)
                        return s
                time.sleep(0.01)
        raise TimeoutError(f"no reply from {self.name}")


def reply_json(srv, resp):
    if srv == "get":
        return {"values": [from_value(v) for v in resp.values], "types": [v.type for v in resp.values]}
    if srv == "get_types":
        return {"types": list(resp.parameter_types)}
    if srv == "describe":
        return {"descriptors": [{"name": d.name, "type": d.type, "read_only": d.read_only} for d in resp.descriptors]}
    if srv == "list":
        return {"names": list(resp.result.names), "prefixes": list(resp.result.prefixes)}
    if srv == "set":
        return {"results": [{"successful": r.successful, "reason": r.reason} for r in resp.results]}
    if srv == "set_atomically":
        return {"result": {"successful": resp.result.successful, "reason": resp.result.reason}}
    raise ValueError(srv)


def run_params(dp, node, calls, timeout):
    deadline = time.monotonic() + timeout
    clients = {srv: ServiceClient(dp, node, *spec) for srv, spec in SERVICES.items()}
    for c in calls:
        srv = c["srv"]
        base, req_t, _ = SERVICES[srv]
        if srv in ("get", "get_types", "describe"):
            req = req_t(names=list(c["names"]))
        elif srv == "list":
            req = req_t(prefixes=list(c.get("prefixes", [])), depth=int(c.get("depth", 0)))
        else:
            req = req_t(parameters=[Parameter(name=k, value=to_value(v)) for k, v in c["params"].items()])
        resp = clients[srv].call(req, deadline)
        emit(event="reply", srv=srv, reply=reply_json(srv, resp))
    return 0


def guid_hex(g):
    return g.bytes.hex() if hasattr(g, "bytes") else bytes(g).hex()


def run_graph(dp, a):
    q = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal, Policy.History.KeepLast(256))
    info_reader = DataReader(dp, Topic(dp, "ros_discovery_info", ParticipantEntitiesInfo, qos=q), qos=q)
    subs_reader = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    pubs_reader = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    probe = guid_hex(dp.guid)
    nodes = {}      # fqn -> (reader gids, writer gids), newest announcement
    endpoints = {}  # guid -> dict
    deadline = time.monotonic() + a.timeout
    settle_until = None
    while True:
        for s in info_reader.take(N=64):
            if isinstance(s, ParticipantEntitiesInfo):
                for n in s.node_entities_info_seq:
                    fqn = n.node_namespace.rstrip("/") + "/" + n.node_name
                    nodes[fqn] = ([bytes(g.data).hex() for g in n.reader_gid_seq], [bytes(g.data).hex() for g in n.writer_gid_seq])
        for reader, kind in ((subs_reader, "reader"), (pubs_reader, "writer")):
            for e in reader.read(N=256):
                try:
                    g, part = guid_hex(e.key), guid_hex(e.participant_key)
                    if part != probe:
                        endpoints[g] = {"kind": kind, "guid": g, "topic": e.topic_name, "type": e.type_name, "participant": part}
                except AttributeError:
                    pass
        on_topic = [e for e in endpoints.values() if e["topic"] == a.topic]
        ready = (
            all(n in nodes for n in a.nodes)
            and all(g in endpoints for n in a.nodes for g in nodes[n][0] + nodes[n][1])
            and sum(e["kind"] == "reader" for e in on_topic) >= a.min_readers
            and sum(e["kind"] == "writer" for e in on_topic) >= a.min_writers
        )
        now = time.monotonic()
        if ready and settle_until is None:
            settle_until = now + a.settle
        if settle_until is not None and now >= settle_until:
            break
        if now > deadline:
            missing = [n for n in a.nodes if n not in nodes]
            emit(error=f"graph not complete within {a.timeout} s", missing_nodes=missing, on_topic=on_topic,
                 nodes={k: {"readers": r, "writers": w} for k, (r, w) in nodes.items()}, endpoints=list(endpoints.values()))
            return 1
        time.sleep(0.05)
    emit(event="graph", probe=probe, nodes={k: {"readers": r, "writers": w} for k, (r, w) in sorted(nodes.items())},
         endpoints=sorted(endpoints.values(), key=lambda e: e["guid"]))
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["graph", "params"])
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--nodes", nargs="*", default=[])
    ap.add_argument("--topic", default="rt/clock")
    ap.add_argument("--min-readers", type=int, default=0)
    ap.add_argument("--min-writers", type=int, default=0)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--node", default="")
    ap.add_argument("--calls", default="[]")
    a = ap.parse_args()
    try:
        domain = int(os.environ.get("ROS_DOMAIN_ID", "0") or "0")
    except ValueError:
        emit(error=f"bad ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID')!r}")
        return 2
    dp = DomainParticipant(domain)
    emit(event="started", mode=a.mode, domain=domain)
    try:
        if a.mode == "graph":
            return run_graph(dp, a)
        return run_params(dp, a.node, json.loads(a.calls), a.timeout)
    except (TimeoutError, ValueError, KeyError) as e:
        emit(error=str(e))
        return 1


if __name__ == "__main__":
    sys.exit(main())
