//! One simulator frame through the node, and the MAVLink setpoint it becomes for an
//! autopilot heading north-east (yaw 45 degrees): the bytes a PX4 would receive.
//!
//! `cargo run --release -p tracking-node --example frame_to_setpoint`

use tracking_env::{Scenario, TrackingEnv};
use tracking_node::autopilot::setpoint;
use tracking_node::mavlink::Message;
use tracking_node::{Encoding, ImageRef, NodeConfig, TrackingNode, VelocityFrame};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sc = Scenario::default();
    let mut env = TrackingEnv::new(sc.clone())?;
    env.reset(7)?;
    let mut node = TrackingNode::new(NodeConfig::for_scenario("learned", &sc))?;
    let f = env.frame();
    let d = node.on_frame(
        &ImageRef::packed(f.width, f.height, Encoding::Rgb8, &f.rgb),
        0.0,
        0.0,
    )?;
    println!(
        "command: forward {:.3} m/s, yaw rate {:.4} rad/s (hold: {:?}; segmentation sees {:?} cells)",
        d.command.forward, d.command.yaw_rate, d.hold, d.target_cells
    );
    let (sp, _) = setpoint(
        d.command,
        VelocityFrame::LocalNed,
        Some(std::f64::consts::FRAC_PI_4),
        0,
        (1, 1),
    );
    println!(
        "SET_POSITION_TARGET_LOCAL_NED: vx {:.3} vy {:.3} vz {:.3} m/s, yaw_rate {:.4} rad/s",
        sp.velocity[0], sp.velocity[1], sp.velocity[2], sp.yaw_rate
    );
    let bytes = Message::SetPositionTargetLocalNed(sp).encode(0, 1, 191);
    println!("{} bytes: {:02x?}", bytes.len(), bytes);
    Ok(())
}
