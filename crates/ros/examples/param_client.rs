//! `param_client NODE get NAME... | set NAME:=VALUE...` — the ROS 2 parameter services of a
//! running node (`/NODE/get_parameters`, `/NODE/set_parameters`, rcl_interfaces), called without a
//! ROS installation, as `ros2 param get/set` calls them. One JSON line per parameter on stdout:
//! `{"name", "value"}` for get, `{"name", "successful", "reason"}` for set. The graph tests use it
//! to check that a running sarcoach node refuses every change (docs/design.md §G14). Values are
//! YAML scalars (`1.5`, `3`, `true`, `text`). Run it on the node's domain (ROS_DOMAIN_ID) and,
//! like every DDS process here, inside a loopback-only network namespace.

use anyhow::{Context as _, Result, anyhow, bail};
use ros2_client::dds::rustdds;
use ros2_client::qos::History;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    Context, Message, Name, Node, NodeName, NodeOptions, Parameter, ParameterValue, QosProfile,
    ServiceMapping, ServiceTypeName,
};
use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;

/// How long to wait for the node's service and its answer.
const PATIENCE: Duration = Duration::from_secs(20);
/// How long one request waits for its answer before it is sent again.
const RETRY: Duration = Duration::from_millis(500);

fn value_of(text: &str) -> Result<ParameterValue> {
    let v: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(text).with_context(|| format!("`{text}` is not a YAML value"))?;
    Ok(match v {
        serde_yaml_ng::Value::Bool(b) => ParameterValue::Boolean(b),
        serde_yaml_ng::Value::Number(n) if n.is_i64() => {
            ParameterValue::Integer(n.as_i64().unwrap_or_default())
        }
        serde_yaml_ng::Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        serde_yaml_ng::Value::String(s) => ParameterValue::String(s),
        other => bail!("`{text}`: only scalars are supported, not {other:?}"),
    })
}

fn shown(v: &ParameterValue) -> serde_json::Value {
    match v {
        ParameterValue::Boolean(b) => (*b).into(),
        ParameterValue::Integer(i) => (*i).into(),
        ParameterValue::Double(d) => (*d).into(),
        ParameterValue::String(s) => s.clone().into(),
        other => format!("{other:?}").into(),
    }
}

/// Calls service `name` of `target` (`get_parameters` or `set_parameters`).
fn call<Q: Message + Clone + 'static, A: Message + 'static>(
    node: &mut Node,
    target: &str,
    name: &str,
    type_name: &str,
    request: Q,
) -> Result<A> {
    // The QoS ros2-client's parameter servers use (reliable, keep last 1).
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
    let client = node
        .create_client::<Q, A>(
            ServiceMapping::Enhanced,
            &Name::new(target, name).map_err(|e| anyhow!("{target}/{name}: {e:?}"))?,
            &ServiceTypeName::new("rcl_interfaces", type_name),
            qos.clone(),
            qos,
        )
        .map_err(|e| anyhow!("client of {target}/{name}: {e:?}"))?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()?;
    rt.block_on(async {
        // A request sent before the server's reader has matched our writer is lost (volatile):
        // ask again until the server answers (asking twice is harmless: a get reads, a set is
        // refused or sets the same value). docs/design.md §G14.
        let started = std::time::Instant::now();
        while started.elapsed() < PATIENCE {
            let id = client
                .async_send_request(request.clone())
                .await
                .map_err(|e| anyhow!("sending to {target}/{name}: {e:?}"))?;
            if let Ok(answer) = tokio::time::timeout(RETRY, client.async_receive_response(id)).await
            {
                return answer.map_err(|e| anyhow!("answer of {target}/{name}: {e:?}"));
            }
        }
        bail!("{target}/{name}: no answer within {} s", PATIENCE.as_secs())
    })
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [target, verb, names @ ..] = args.as_slice() else {
        bail!("usage: param_client NODE get NAME... | set NAME:=VALUE...")
    };
    let target = if target.starts_with('/') {
        target.clone()
    } else {
        format!("/{target}")
    };
    sarcoach_ros::dds::init_logging(None);
    let (domain, local) = (
        sarcoach_ros::dds::domain_id()?,
        sarcoach_ros::dds::localhost_only()?,
    );
    // A client started at the same instant as the nodes may find its default user-traffic port
    // taken, as a node may (docs/design.md §G24): then no answer could reach it.
    let participant = sarcoach_ros::dds::on_its_own_user_port(domain, || {
        let mut builder = rustdds::DomainParticipantBuilder::new(domain);
        if local {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        builder
            .build()
            .map_err(|e| anyhow!("creating the DDS participant: {e:?}"))
    })?;
    let context = Context::from_domain_participant(participant)
        .map_err(|e| anyhow!("creating the ROS 2 context: {e:?}"))?;
    let mut node = context
        .new_node(
            NodeName::new("/", "param_client").map_err(|e| anyhow!("{e:?}"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| anyhow!("creating the node: {e:?}"))?;
    let spinner = node.spinner().map_err(|e| anyhow!("spinner: {e:?}"))?;
    std::thread::spawn(move || futures::executor::block_on(spinner.spin()));
    match verb.as_str() {
        "get" => {
            let answer: GetParametersResponse = call(
                &mut node,
                &target,
                "get_parameters",
                "GetParameters",
                GetParametersRequest {
                    names: names.to_vec(),
                },
            )?;
            for (name, v) in names.iter().zip(answer.values) {
                println!(
                    "{}",
                    serde_json::json!({ "name": name, "value": shown(&ParameterValue::from(v)) })
                );
            }
        }
        "set" => {
            let mut parameter = Vec::new();
            for a in names {
                let (name, value) = a
                    .split_once(":=")
                    .with_context(|| format!("`{a}`: expected NAME:=VALUE"))?;
                parameter.push(
                    Parameter {
                        name: name.to_string(),
                        value: value_of(value)?,
                    }
                    .into(),
                );
            }
            let answer: SetParametersResponse = call(
                &mut node,
                &target,
                "set_parameters",
                "SetParameters",
                SetParametersRequest { parameter },
            )?;
            for (a, r) in names.iter().zip(answer.results) {
                let name = a.split_once(":=").map_or(a.as_str(), |(n, _)| n);
                println!(
                    "{}",
                    serde_json::json!({ "name": name, "successful": r.successful, "reason": r.reason })
                );
            }
        }
        other => bail!("`{other}`: expected get or set"),
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
