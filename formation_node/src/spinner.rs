//! The node's background task, in place of ros2-client's `Spinner`.
//!
//! ros2-client's `Node::spinner()` also subscribes `/clock` as `builtin_interfaces/msg/Time`
//! (unconditionally, from a reader that belongs to no node in `ros_discovery_info`), so that
//! `/clock` carried two types on the graph beside our `rosgraph_msgs/msg/Clock` reader
//! ([`crate::clock`]). This spinner does the rest of what that one does, and nothing else:
//!
//! * the six `rcl_interfaces` parameter services of the node, with the names, types, QoS and
//!   service mapping (`Enhanced`) of ros2-client's, answered from the node's own parameter store
//!   (`Node::get_parameter` / `set_parameter` / `list_parameters`), so `ros2 param get/set/list`
//!   and `describe` behave as before;
//! * match tracking from the participant's status stream (`RemoteReaderMatched` /
//!   `RemoteWriterMatched` / `ReaderLost` / `WriterLost`): [`MatchTracker`], used by
//!   `NodeShell::subscription_count` / `wait_for_subscription` and the publisher counterparts.
//!   ros2-client's `Publisher::get_subscription_count(&node)` and `wait_for_subscription(&node)`
//!   need ros2-client's spinner and no longer work: use the `NodeShell` methods.
//!
//! Not done (nothing in the project uses it): reading other participants' `ros_discovery_info`
//! (`Node::status_receiver` events). The node's own `ros_discovery_info` is published by the
//! ros2-client `Context` whenever the node creates a reader or writer, without any spinner.

use std::{
    collections::{BTreeMap, BTreeSet},
    future::Future,
    sync::{Arc, Mutex, RwLock, Weak},
};

use futures::StreamExt;
use ros2_client::{
    parameters::{raw, Parameter, ParameterDescriptor, ParameterValue},
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest, GetParameterTypesResponse,
        GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
        ListParametersResult, SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    service::{Server, ServiceMapping},
    Context, Message, Name, Node, QosProfile, ServiceTypeName,
};
use rustdds::{DomainParticipantStatusEvent, StatusEvented, GUID};
use tokio::{
    sync::{oneshot, watch},
    task::JoinHandle,
};

use crate::error::{Error, ParamSetError, Result};

/// The parameter services' mapping, as ros2-client's (rmw_fastrtps: request id in the RTPS
/// related-sample-identity; clients that send none get replies keyed by the request's own
/// writer GUID and sequence number).
pub const PARAMETER_SERVICE_MAPPING: ServiceMapping = ServiceMapping::Enhanced;

/// QoS of the parameter services' request and reply topics, as ros2-client's: reliable,
/// volatile, keep-last 1.
pub fn parameter_service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1 })
}

/// The six parameter services' base names (under the node's fully qualified name).
pub const PARAMETER_SERVICES: [&str; 6] = [
    "get_parameters",
    "get_parameter_types",
    "set_parameters",
    "set_parameters_atomically",
    "list_parameters",
    "describe_parameters",
];

// ------------------------------------------------------------------------------------------
// Match tracking

/// Which remote readers each local writer is matched with, and which remote writers each local
/// reader, as the participant's discovery reports them. Shared by the spinner (writes) and the
/// node's users (reads).
#[derive(Debug, Default)]
pub struct MatchTracker {
    writers_to_remote_readers: Mutex<BTreeMap<GUID, BTreeSet<GUID>>>,
    readers_to_remote_writers: Mutex<BTreeMap<GUID, BTreeSet<GUID>>>,
    /// Bumped on every change, for waiters.
    generation: watch::Sender<u64>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl MatchTracker {
    pub fn new() -> Arc<MatchTracker> {
        Arc::new(MatchTracker::default())
    }

    /// Apply one participant status event. Returns true if it changed a match.
    pub fn apply(&self, ev: &DomainParticipantStatusEvent) -> bool {
        let changed = match ev {
            DomainParticipantStatusEvent::RemoteReaderMatched { local_writer, remote_reader } => {
                lock(&self.writers_to_remote_readers).entry(*local_writer).or_default().insert(*remote_reader)
            }
            DomainParticipantStatusEvent::RemoteWriterMatched { local_reader, remote_writer } => {
                lock(&self.readers_to_remote_writers).entry(*local_reader).or_default().insert(*remote_writer)
            }
            DomainParticipantStatusEvent::ReaderLost { guid, .. } => {
                lock(&self.writers_to_remote_readers).values_mut().fold(false, |c, s| s.remove(guid) | c)
            }
            DomainParticipantStatusEvent::WriterLost { guid, .. } => {
                lock(&self.readers_to_remote_writers).values_mut().fold(false, |c, s| s.remove(guid) | c)
            }
            _ => false,
        };
        if changed {
            self.generation.send_modify(|g| *g += 1);
        }
        changed
    }

    /// Remote readers matched with the local writer `writer`.
    pub fn subscription_count(&self, writer: GUID) -> usize {
        lock(&self.writers_to_remote_readers).get(&writer).map_or(0, BTreeSet::len)
    }

    /// Remote writers matched with the local reader `reader`.
    pub fn publisher_count(&self, reader: GUID) -> usize {
        lock(&self.readers_to_remote_writers).get(&reader).map_or(0, BTreeSet::len)
    }

    /// Resolves once `count()` is at least 1 (at once if it already is).
    fn wait_for(
        self: &Arc<Self>,
        count: impl Fn(&MatchTracker) -> usize + Send + 'static,
    ) -> impl Future<Output = ()> + Send + 'static {
        let me = Arc::clone(self);
        async move {
            // Subscribe before checking, so a change between check and wait is not missed.
            let mut rx = me.generation.subscribe();
            while count(&me) == 0 {
                if rx.changed().await.is_err() {
                    return; // cannot happen: `me` holds the sender
                }
            }
        }
    }

    /// Resolves once the local writer `writer` has a matched remote reader.
    pub fn wait_for_subscription(self: &Arc<Self>, writer: GUID) -> impl Future<Output = ()> + Send + 'static {
        self.wait_for(move |m| m.subscription_count(writer))
    }

    /// Resolves once the local reader `reader` has a matched remote writer.
    pub fn wait_for_publisher(self: &Arc<Self>, reader: GUID) -> impl Future<Output = ()> + Send + 'static {
        self.wait_for(move |m| m.publisher_count(reader))
    }
}

// ------------------------------------------------------------------------------------------
// Parameter services: the answers (pure functions of the node's parameters)

/// What the services need from a node's parameter store.
pub trait ParameterAccess {
    fn get(&self, name: &str) -> Option<ParameterValue>;
    fn set(&self, name: &str, value: ParameterValue) -> std::result::Result<(), ParamSetError>;
    fn names(&self) -> Vec<String>;
    fn allow_undeclared(&self) -> bool;
}

impl ParameterAccess for Node {
    fn get(&self, name: &str) -> Option<ParameterValue> {
        self.get_parameter(name)
    }
    fn set(&self, name: &str, value: ParameterValue) -> std::result::Result<(), ParamSetError> {
        self.set_parameter(name, value).map_err(|reason| ParamSetError::Refused { name: name.to_string(), reason })
    }
    fn names(&self) -> Vec<String> {
        self.list_parameters()
    }
    fn allow_undeclared(&self) -> bool {
        self.allow_undeclared_parameters()
    }
}

/// `GetParameters`: the values, `NOT_SET` for unknown names.
pub fn get_parameters(p: &impl ParameterAccess, req: &GetParametersRequest) -> GetParametersResponse {
    let values =
        req.names.iter().map(|n| raw::ParameterValue::from(p.get(n).unwrap_or(ParameterValue::NotSet))).collect();
    GetParametersResponse { values }
}

/// `GetParameterTypes`: the `ParameterType` codes, `NOT_SET` (0) for unknown names.
pub fn get_parameter_types(p: &impl ParameterAccess, req: &GetParameterTypesRequest) -> GetParameterTypesResponse {
    let values = req
        .names
        .iter()
        .map(|n| ParameterValue::to_parameter_type_raw(&p.get(n).unwrap_or(ParameterValue::NotSet)))
        .collect();
    GetParameterTypesResponse { values }
}

/// `SetParameters`: each parameter on its own, one result each (the node's rules apply:
/// `use_sim_time` must be a bool, undeclared names and type changes only if allowed).
pub fn set_parameters(p: &impl ParameterAccess, req: &SetParametersRequest) -> SetParametersResponse {
    let results = req
        .parameter
        .iter()
        .cloned()
        .map(Parameter::from)
        .map(|Parameter { name, value }| answer_of(p.set(&name, value)))
        .collect();
    SetParametersResponse { results }
}

/// The checks ros2-client's parameter store makes before it applies a value (the project's
/// nodes install no validator of their own).
fn check_settable(
    p: &impl ParameterAccess,
    name: &str,
    value: &ParameterValue,
) -> std::result::Result<(), ParamSetError> {
    let existing = p.get(name);
    if existing.is_none() && !p.allow_undeclared() {
        return Err(ParamSetError::Undeclared { name: name.to_string() });
    }
    if !p.allow_undeclared() {
        if let Some(old) = &existing {
            let unset = |v: &ParameterValue| matches!(v, ParameterValue::NotSet);
            if !unset(value) && !unset(old) && std::mem::discriminant(old) != std::mem::discriminant(value) {
                return Err(ParamSetError::TypeChange {
                    name: name.to_string(),
                    from: old.to_parameter_type(),
                    to: value.to_parameter_type(),
                });
            }
        }
    }
    if name == "use_sim_time" && !matches!(value, ParameterValue::Boolean(_)) {
        return Err(ParamSetError::NotBoolean { name: name.to_string() });
    }
    Ok(())
}

/// `SetParametersAtomically`: every value checked first; none is set unless all pass.
pub fn set_parameters_atomically(
    p: &impl ParameterAccess,
    req: &SetParametersRequest,
) -> SetParametersAtomicallyResponse {
    let params: Vec<Parameter> = req.parameter.iter().cloned().map(Parameter::from).collect();
    let result = params
        .iter()
        .try_for_each(|q| check_settable(p, &q.name, &q.value))
        .and_then(|()| params.into_iter().try_for_each(|Parameter { name, value }| p.set(&name, value)));
    SetParametersAtomicallyResponse { result: answer_of(result) }
}

/// The service answer for a set: success, or failure with the error's text as the reason.
fn answer_of(result: std::result::Result<(), ParamSetError>) -> raw::SetParametersResult {
    raw::SetParametersResult::from(result.map_err(|e| e.to_string()))
}

/// `ListParameters`, with rclcpp's semantics (as ros2-client's): without prefixes, the names
/// with fewer than `depth` dots (`depth` 0 = unlimited); with prefixes, the names equal to a
/// prefix or below `prefix.` within `depth` further levels. `prefixes` of the answer: the
/// distinct namespaces (up to the last dot) of the listed names.
pub fn list_parameters(p: &impl ParameterAccess, req: &ListParametersRequest) -> ListParametersResponse {
    let depth = req.depth;
    let within_depth = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
    let mut result = ListParametersResult { names: vec![], prefixes: vec![] };
    let mut names = p.names();
    names.sort();
    for name in names {
        let all = req.prefixes.is_empty() && within_depth(&name);
        let under = req.prefixes.iter().any(|prefix| {
            name == *prefix
                || name
                    .strip_prefix(prefix.as_str())
                    .and_then(|rest| rest.strip_prefix('.'))
                    .is_some_and(|rest| within_depth(&format!(".{rest}")))
        });
        if all || under {
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|q| q == ns) {
                    result.prefixes.push(ns.to_string());
                }
            }
            result.names.push(name);
        }
    }
    ListParametersResponse { result }
}

/// `DescribeParameters`: the type of each known parameter; "unknown parameter" (read-only,
/// `NOT_SET`) for the others.
pub fn describe_parameters(p: &impl ParameterAccess, req: &DescribeParametersRequest) -> DescribeParametersResponse {
    let values = req
        .names
        .iter()
        .map(|n| match p.get(n) {
            Some(v) => ParameterDescriptor::from_value(n, &v),
            None => ParameterDescriptor::unknown(n),
        })
        .map(raw::ParameterDescriptor::from)
        .collect();
    DescribeParametersResponse { values }
}

// ------------------------------------------------------------------------------------------
// The task

type Srv<Q, R> = Server<Q, R>;

struct ParameterServers {
    get: Srv<GetParametersRequest, GetParametersResponse>,
    get_types: Srv<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Srv<SetParametersRequest, SetParametersResponse>,
    set_atomically: Srv<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Srv<ListParametersRequest, ListParametersResponse>,
    describe: Srv<DescribeParametersRequest, DescribeParametersResponse>,
}

fn server<Q, R>(node: &mut Node, base: &str, type_name: &str) -> Result<Server<Q, R>>
where
    Q: Message + Clone + 'static,
    R: Message + 'static,
{
    let fqn = node.fully_qualified_name();
    let name = Name::new(&fqn, base).map_err(|e| Error::dds(format!("service name {fqn}/{base}"), e))?;
    node.create_server(
        PARAMETER_SERVICE_MAPPING,
        &name,
        &ServiceTypeName::new("rcl_interfaces", type_name),
        parameter_service_qos(),
        parameter_service_qos(),
    )
    .map_err(|e| Error::dds(format!("create service {fqn}/{base} (rcl_interfaces/srv/{type_name})"), e))
}

impl ParameterServers {
    fn create(node: &mut Node) -> Result<ParameterServers> {
        Ok(ParameterServers {
            get: server(node, PARAMETER_SERVICES[0], "GetParameters")?,
            get_types: server(node, PARAMETER_SERVICES[1], "GetParameterTypes")?,
            set: server(node, PARAMETER_SERVICES[2], "SetParameters")?,
            set_atomically: server(node, PARAMETER_SERVICES[3], "SetParametersAtomically")?,
            list: server(node, PARAMETER_SERVICES[4], "ListParameters")?,
            describe: server(node, PARAMETER_SERVICES[5], "DescribeParameters")?,
        })
    }
}

/// The running spinner: stop it with [`Spinner::stop`] (or by dropping it).
pub struct Spinner {
    stop: Option<oneshot::Sender<()>>,
    task: Option<JoinHandle<()>>,
    matches: Arc<MatchTracker>,
}

impl std::fmt::Debug for Spinner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spinner").field("running", &self.task.as_ref().is_some_and(|t| !t.is_finished())).finish()
    }
}

/// Answer one request, if the node still exists.
async fn answer<Q, R>(
    srv: &Server<Q, R>,
    what: &str,
    req: ros2_client::ReadResult<(ros2_client::RmwRequestId, Q)>,
    node: &Weak<RwLock<Node>>,
    f: impl FnOnce(&Node, &Q) -> R,
) where
    Q: Message + Clone + std::fmt::Debug + 'static,
    R: Message + std::fmt::Debug + 'static,
{
    let (id, req) = match req {
        Ok(x) => x,
        Err(e) => {
            log::warn!("{what}: bad request: {e:?}");
            return;
        }
    };
    let Some(node) = node.upgrade() else { return };
    // The lock is held only for the answer (never across an await).
    let resp = {
        let n = node.read().unwrap_or_else(|e| e.into_inner());
        f(&n, &req)
    };
    log::debug!("{what}: {req:?} -> {resp:?}");
    if let Err(e) = srv.async_send_response(id, resp).await {
        log::warn!("{what}: cannot send the response: {e:?}");
    }
}

impl Spinner {
    /// Create the parameter services on `node` and start the task (on the current tokio
    /// runtime). `context` must be the node's; the task consumes its participant's status
    /// events, so no other consumer (such as ros2-client's `Spinner`) may run on it.
    pub fn start(node: &Arc<RwLock<Node>>, context: &Context) -> Result<Spinner> {
        let rt = tokio::runtime::Handle::try_current().map_err(|_| Error::NoRuntime("Spinner::start"))?;
        let servers = {
            let mut n = node.write().unwrap_or_else(|e| e.into_inner());
            ParameterServers::create(&mut n)?
        };
        let matches = MatchTracker::new();
        let (stop_tx, stop_rx) = oneshot::channel();
        let participant = context.domain_participant();
        let weak = Arc::downgrade(node);
        let m = Arc::clone(&matches);
        let task = rt.spawn(async move {
            let listener = participant.status_listener();
            let status = listener.as_async_status_stream();
            futures::pin_mut!(status);
            let s = &servers;
            let get = s.get.receive_request_stream();
            let get_types = s.get_types.receive_request_stream();
            let set = s.set.receive_request_stream();
            let set_atomically = s.set_atomically.receive_request_stream();
            let list = s.list.receive_request_stream();
            let describe = s.describe.receive_request_stream();
            futures::pin_mut!(get, get_types, set, set_atomically, list, describe, stop_rx);
            loop {
                tokio::select! {
                    _ = &mut stop_rx => break,
                    Some(ev) = status.next() => { m.apply(&ev); }
                    Some(r) = get.next() => answer(&s.get, "get_parameters", r, &weak, get_parameters).await,
                    Some(r) = get_types.next() => answer(&s.get_types, "get_parameter_types", r, &weak, get_parameter_types).await,
                    Some(r) = set.next() => answer(&s.set, "set_parameters", r, &weak, set_parameters).await,
                    Some(r) = set_atomically.next() => answer(&s.set_atomically, "set_parameters_atomically", r, &weak, set_parameters_atomically).await,
                    Some(r) = list.next() => answer(&s.list, "list_parameters", r, &weak, list_parameters).await,
                    Some(r) = describe.next() => answer(&s.describe, "describe_parameters", r, &weak, describe_parameters).await,
                    else => break,
                }
            }
        });
        Ok(Spinner { stop: Some(stop_tx), task: Some(task), matches })
    }

    /// The match tracker fed by this spinner.
    pub fn matches(&self) -> &Arc<MatchTracker> {
        &self.matches
    }

    /// Stop the task and wait (at most `timeout`) for it to end; its services are dropped then.
    pub async fn stop(mut self, timeout: std::time::Duration) -> Result<()> {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        match self.task.take() {
            Some(t) => match tokio::time::timeout(timeout, t).await {
                Ok(Ok(())) => Ok(()),
                Ok(Err(join)) => Err(Error::Shutdown(format!("spinner task: {join}"))),
                Err(_) => Err(Error::Shutdown(format!("spinner did not stop within {timeout:?}"))),
            },
            None => Ok(()),
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        // Dropping the sender stops the task at its next poll.
        self.stop.take();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parameter store with ros2-client's rules for nodes without a validator.
    struct Store {
        values: Mutex<BTreeMap<String, ParameterValue>>,
        allow_undeclared: bool,
    }
    impl Store {
        fn new(allow_undeclared: bool, v: &[(&str, ParameterValue)]) -> Store {
            let values = v.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
            Store { values: Mutex::new(values), allow_undeclared }
        }
    }
    impl ParameterAccess for Store {
        fn get(&self, name: &str) -> Option<ParameterValue> {
            lock(&self.values).get(name).cloned()
        }
        fn set(&self, name: &str, value: ParameterValue) -> std::result::Result<(), ParamSetError> {
            check_settable(self, name, &value)?;
            lock(&self.values).insert(name.to_string(), value);
            Ok(())
        }
        fn names(&self) -> Vec<String> {
            lock(&self.values).keys().cloned().collect()
        }
        fn allow_undeclared(&self) -> bool {
            self.allow_undeclared
        }
    }

    fn raw_param(name: &str, v: ParameterValue) -> raw::Parameter {
        Parameter { name: name.into(), value: v }.into()
    }

    #[test]
    fn list_follows_rclcpp_depth_and_prefix_rules() {
        let s = Store::new(
            true,
            &[
                ("a", ParameterValue::Integer(1)),
                ("b.c", ParameterValue::Integer(2)),
                ("b.d.e", ParameterValue::Integer(3)),
            ],
        );
        let list = |prefixes: &[&str], depth| {
            let r = list_parameters(
                &s,
                &ListParametersRequest { prefixes: prefixes.iter().map(|p| p.to_string()).collect(), depth },
            );
            (r.result.names, r.result.prefixes)
        };
        let v = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(list(&[], 0), (v(&["a", "b.c", "b.d.e"]), v(&["b", "b.d"])));
        assert_eq!(list(&[], 1), (v(&["a"]), v(&[])));
        assert_eq!(list(&[], 2), (v(&["a", "b.c"]), v(&["b"])));
        assert_eq!(list(&["b"], 0), (v(&["b.c", "b.d.e"]), v(&["b", "b.d"])));
        assert_eq!(list(&["b"], 2), (v(&["b.c"]), v(&["b"])));
        assert_eq!(list(&["b.c"], 0), (v(&["b.c"]), v(&["b"])));
    }

    #[test]
    fn get_types_and_set_rules() {
        let s =
            Store::new(false, &[("use_sim_time", ParameterValue::Boolean(false)), ("k", ParameterValue::Double(0.5))]);
        let names = vec!["k".to_string(), "nope".to_string()];
        let got = get_parameters(&s, &GetParametersRequest { names: names.clone() });
        assert_eq!((got.values[0].ptype, got.values[0].double_value, got.values[1].ptype), (3, 0.5, 0));
        assert_eq!(get_parameter_types(&s, &GetParameterTypesRequest { names }).values, vec![3, 0]);
        let r = set_parameters(
            &s,
            &SetParametersRequest {
                parameter: vec![
                    raw_param("k", ParameterValue::Double(2.0)),
                    raw_param("k", ParameterValue::Integer(2)),
                    raw_param("nope", ParameterValue::Integer(1)),
                    raw_param("use_sim_time", ParameterValue::Integer(1)),
                ],
            },
        );
        let ok: Vec<bool> = r.results.iter().map(|x| x.successful).collect();
        assert_eq!(ok, vec![true, false, false, false]);
        // the reasons word it as ros2-client's parameter store does
        let reasons: Vec<&str> = r.results.iter().map(|x| x.reason.as_str()).collect();
        assert_eq!(
            reasons[1..],
            [
                "Cannot change type of parameter 'k' from Double to Integer.",
                "Setting undeclared parameter 'nope' is not allowed.",
                "Cannot change type of parameter 'use_sim_time' from Bool to Integer.",
            ]
        );
        let open = Store::new(true, &[("use_sim_time", ParameterValue::Boolean(false))]);
        let e = open.set("use_sim_time", ParameterValue::Integer(1)).unwrap_err();
        assert_eq!(e.to_string(), "Parameter 'use_sim_time' must be Boolean.");
        assert_eq!(s.get("k"), Some(ParameterValue::Double(2.0)));
        // atomically: one bad value, nothing changes.
        let r = set_parameters_atomically(
            &s,
            &SetParametersRequest {
                parameter: vec![
                    raw_param("k", ParameterValue::Double(3.0)),
                    raw_param("nope", ParameterValue::Integer(1)),
                ],
            },
        );
        assert!(!r.result.successful && r.result.reason.contains("nope"), "{:?}", r.result);
        assert_eq!(s.get("k"), Some(ParameterValue::Double(2.0)));
        let d = describe_parameters(&s, &DescribeParametersRequest { names: vec!["k".into(), "nope".into()] });
        assert_eq!((d.values[0].r#type, d.values[1].r#type, d.values[1].read_only), (3, 0, true));
    }

    #[tokio::test]
    async fn match_tracker_counts_and_wakes_waiters() {
        use rustdds::LostReason;
        let m = MatchTracker::new();
        let g = |last: u8| GUID::from_bytes([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0, 0, last, 0x03]);
        let (w, r1, r2) = (g(1), g(2), g(3));
        let wait = tokio::spawn(m.wait_for_subscription(w));
        tokio::task::yield_now().await;
        assert!(!wait.is_finished());
        assert!(m.apply(&DomainParticipantStatusEvent::RemoteReaderMatched { local_writer: w, remote_reader: r1 }));
        assert!(
            !m.apply(&DomainParticipantStatusEvent::RemoteReaderMatched { local_writer: w, remote_reader: r1 }),
            "duplicate"
        );
        m.apply(&DomainParticipantStatusEvent::RemoteReaderMatched { local_writer: w, remote_reader: r2 });
        tokio::time::timeout(std::time::Duration::from_secs(5), wait).await.expect("waiter woken").unwrap();
        assert_eq!(m.subscription_count(w), 2);
        m.apply(&DomainParticipantStatusEvent::ReaderLost { guid: r1, reason: LostReason::Disposed });
        assert_eq!((m.subscription_count(w), m.publisher_count(w)), (1, 0));
    }
}
