//! What every subcommand shares: the node's settings from the command line, and the log
//! line of a change of hold state.

use std::path::PathBuf;

use anyhow::Context;
use tracking_env::Scenario;
use tracking_node::{Decision, Hold, MavlinkConfig, NodeConfig, VelocityFrame};

/// The node's settings.
#[derive(clap::Args, Clone)]
pub struct NodeArgs {
    /// The controller: a shipped model (`learned`), a `.safetensors` path, `kcf`, `mil`
    /// or `hover`.
    #[arg(long, default_value = "learned")]
    pub controller: String,
    /// The scenario the model was trained on: its camera and command scales (c_fb, c_yaw).
    #[arg(long, default_value = "train")]
    pub trained_on: String,
    /// A TOML file of node settings (NodeConfig's keys), over the scenario's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The source camera's horizontal field of view, degrees (default: the model's).
    #[arg(long)]
    pub source_hfov_deg: Option<f64>,
}

impl NodeArgs {
    /// The node configuration these arguments give.
    pub fn config(&self) -> anyhow::Result<NodeConfig> {
        let mut c = match &self.config {
            Some(p) => NodeConfig::from_toml_file(p)?,
            None => {
                let sc = Scenario::load(&self.trained_on, None)
                    .with_context(|| format!("scenario {}", self.trained_on))?;
                NodeConfig::for_scenario(&self.controller, &sc)
            }
        };
        if self.config.is_some() {
            c.controller.clone_from(&self.controller);
        }
        if self.source_hfov_deg.is_some() {
            c.source_hfov_deg = self.source_hfov_deg;
        }
        c.validate()?;
        Ok(c)
    }
}

/// The MAVLink output's settings.
#[derive(clap::Args, Clone)]
pub struct MavlinkArgs {
    /// Sends MAVLink setpoints to this `host:port` (PX4 SITL: 127.0.0.1:14540).
    #[arg(long)]
    pub mavlink: Option<String>,
    /// The setpoints' frame: local-ned (PX4, rotated by the autopilot's yaw), body-ned
    /// (PX4), body-offset-ned (ArduPilot).
    #[arg(long, default_value = "local-ned")]
    pub mavlink_frame: String,
    /// Setpoints per second.
    #[arg(long, default_value_t = 20.0)]
    pub setpoint_hz: f64,
}

impl MavlinkArgs {
    /// The link's configuration, if one was asked for.
    pub fn config(&self) -> anyhow::Result<Option<MavlinkConfig>> {
        let Some(target) = &self.mavlink else {
            return Ok(None);
        };
        let frame: VelocityFrame = self.mavlink_frame.parse()?;
        let c = MavlinkConfig {
            target: target.clone(),
            frame,
            setpoint_hz: self.setpoint_hz,
            ..MavlinkConfig::default()
        };
        c.validate()?;
        Ok(Some(c))
    }
}

/// Logs a change of hold state (to stderr): the hold and why, or that it flies again.
pub fn log_change(last: &mut Option<Option<Hold>>, d: &Decision, t: f64) {
    let kind = |h: &Option<Hold>| h.as_ref().map(std::mem::discriminant);
    let changed = match last {
        None => true,
        Some(prev) => kind(prev) != kind(&d.hold),
    };
    if changed {
        match &d.hold {
            Some(h) => eprintln!("[{t:10.3}] {h}"),
            None => eprintln!("[{t:10.3}] flying"),
        }
        *last = Some(d.hold.clone());
    }
}
