//! What every node binary does first and last: split the ROS arguments off, start logging, load
//! the parameters, build the async runtime; report an error as one line and a non-zero exit.

use crate::rosargs::{self, RosArgs};
use crate::settings::{self, GraphSettings, Loaded};
use anyhow::Result;

/// A node's configuration.
pub struct Boot<G: GraphSettings> {
    /// The node's own arguments, program name first (for clap).
    pub own: Vec<String>,
    /// The ROS arguments.
    pub ros: RosArgs,
    /// Parameters and graph settings.
    pub loaded: Loaded<G>,
}

/// Parses the command line of node block `block` and loads its parameters.
pub fn boot<G: GraphSettings>(block: &str) -> Result<Boot<G>> {
    let mut args = std::env::args();
    let program = args.next().unwrap_or_else(|| block.to_string());
    let (mut own, ros) = rosargs::split(args)?;
    crate::dds::init_logging(ros.log_level.as_deref());
    own.insert(0, program);
    let loaded = settings::load(block, &sarcoach_config::default_dir(), &ros)?;
    Ok(Boot { own, ros, loaded })
}

/// A single-threaded async runtime with timers.
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()?)
}

/// The exit code of a node's result (the error is printed as one line).
pub fn exit(result: Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
