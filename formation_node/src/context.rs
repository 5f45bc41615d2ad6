//! The ros2-client [`Context`] on the domain given by `ROS_DOMAIN_ID`, and node creation.

use ros2_client::{Context, Node, NodeOptions};

use crate::{
    error::{Error, Result},
    names::NameResolver,
    params::Params,
    security::{self, Enclave, SecurityEnv, SecurityError, SecurityPlan, Strategy},
};

/// Highest usable domain id (the RTPS port formula overflows above 232).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Parse a `ROS_DOMAIN_ID` value: unset or empty (after trimming) is 0.
pub fn parse_domain_id(value: Option<&str>) -> Result<u16> {
    let Some(raw) = value else { return Ok(0) };
    let v = raw.trim();
    if v.is_empty() {
        return Ok(0);
    }
    let n: u64 = v.parse().map_err(|_| Error::DomainId {
        value: raw.to_string(),
        reason: format!("not a non-negative integer (expected 0..={MAX_DOMAIN_ID})"),
    })?;
    if n > MAX_DOMAIN_ID as u64 {
        return Err(Error::DomainId { value: raw.to_string(), reason: format!("out of range 0..={MAX_DOMAIN_ID}") });
    }
    Ok(n as u16)
}

/// The domain id from the environment variable `ROS_DOMAIN_ID`.
pub fn domain_id_from_env() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) => parse_domain_id(Some(&v)),
        Err(std::env::VarError::NotPresent) => Ok(0),
        Err(std::env::VarError::NotUnicode(v)) => {
            Err(Error::DomainId { value: v.to_string_lossy().into_owned(), reason: "not valid UTF-8".into() })
        }
    }
}

/// A Context on `domain` (an open participant).
pub fn create_context_on(domain: u16) -> Result<Context> {
    create_secured_context_on(domain, None)
}

/// A Context on `domain`, secured from `enclave` (DDS Security, issue 20) when given. The
/// enclave's files are checked first ([`security::check_enclave`]); a participant DDS refuses is
/// [`SecurityError::Dds`] naming the enclave, never an open participant instead.
pub fn create_secured_context_on(domain: u16, enclave: Option<(&Enclave, Option<u64>)>) -> Result<Context> {
    let builder = rustdds::DomainParticipantBuilder::new(domain);
    let dp = match enclave {
        None => builder.build().map_err(|e| Error::dds(format!("create DDS participant on domain {domain}"), e))?,
        Some((enclave, fingerprint)) => {
            security::check_enclave(enclave, fingerprint)?;
            secured(builder, enclave)?
                .build()
                .map_err(|e| SecurityError::Dds { dir: enclave.dir.clone(), reason: format!("{e:?}") })?
        }
    };
    Context::from_domain_participant(dp).map_err(|e| Error::dds("create ROS 2 context", e))
}

#[cfg(feature = "security")]
fn secured(
    builder: rustdds::DomainParticipantBuilder,
    enclave: &Enclave,
) -> std::result::Result<rustdds::DomainParticipantBuilder, SecurityError> {
    // key.pem is unencrypted, as sros2 (and tools/make_keystore.sh) write it
    let files = rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(&enclave.dir, String::new());
    Ok(builder.builtin_security(files))
}

#[cfg(not(feature = "security"))]
fn secured(
    _builder: rustdds::DomainParticipantBuilder,
    _enclave: &Enclave,
) -> std::result::Result<rustdds::DomainParticipantBuilder, SecurityError> {
    Err(SecurityError::NotBuilt)
}

/// The Context a node gets: [`security::plan`] from the environment and `--enclave`; open when
/// security is off, or permissive and impossible (logged); an error with `Enforce`.
pub fn create_node_context(
    domain: u16,
    ros_enclave: Option<&str>,
    node_fqn: &str,
    fingerprint: Option<u64>,
) -> Result<Context> {
    match security::plan(&SecurityEnv::from_env(), ros_enclave, node_fqn, security::BUILT_WITH_SECURITY)? {
        SecurityPlan::Open => create_context_on(domain),
        SecurityPlan::OpenPermissive(why) => {
            log::warn!("DDS Security not enabled (ROS_SECURITY_STRATEGY is not Enforce): {why}");
            create_context_on(domain)
        }
        SecurityPlan::Secure(enclave) => {
            let secured = create_secured_context_on(domain, Some((&enclave, fingerprint)));
            match (secured, enclave.strategy) {
                (Ok(ctx), _) => {
                    log::info!("DDS Security: enclave {} ({})", enclave.name, enclave.dir.display());
                    Ok(ctx)
                }
                (Err(e), Strategy::Permissive) => {
                    log::warn!("DDS Security not enabled (ROS_SECURITY_STRATEGY is not Enforce): {e}");
                    create_context_on(domain)
                }
                (Err(e), Strategy::Enforce) => Err(e),
            }
        }
    }
}

/// A Context on the domain from `ROS_DOMAIN_ID` (0 if unset).
pub fn create_context() -> Result<Context> {
    create_context_on(domain_id_from_env()?)
}

/// Node options: rosout on, every parameter in `params` declared (so `ros2 param list/get` see
/// them), undeclared parameters allowed. The parameter services are the project's
/// ([`crate::spinner`]), not ros2-client's (which come only with its `Spinner`).
pub fn node_options(params: &Params) -> NodeOptions {
    let mut opts = NodeOptions::new()
        .enable_rosout(true)
        .read_rosout(false)
        .start_parameter_services(false)
        .allow_undeclared_parameters(true);
    for (name, value) in params.iter() {
        // ros2-client requires use_sim_time to be a bool; a wrong type is reported by
        // the caller through Params::get_bool, so only declare it when it is one.
        if name == "use_sim_time" && value.as_bool().is_none() {
            continue;
        }
        opts = opts.declare_parameter(name, crate::params::to_ros(value));
    }
    opts
}

/// Create the node named by `names` (namespace and base name) with [`node_options`].
pub fn create_node(ctx: &Context, names: &NameResolver, params: &Params) -> Result<Node> {
    let nn = names.ros_node_name()?;
    ctx.new_node(nn, node_options(params)).map_err(|e| Error::dds(format!("create node {}", names.node_fqn()), e))
}
