//! `tracking-node ros2`: the live node on ROS 2 topics, with an optional MAVLink stream.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use tracking_node::mavlink::Message;
use tracking_node::ros2::{Ros2Config, Ros2Io};
use tracking_node::sim::quantile;
use tracking_node::{Hold, MavlinkLink, TrackingNode};

use crate::output::{MavlinkArgs, NodeArgs, log_change};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    node: NodeArgs,
    #[command(flatten)]
    mavlink: MavlinkArgs,
    /// The camera topic (sensor_msgs/msg/Image).
    #[arg(long, default_value = "/camera/image_raw")]
    image_topic: String,
    /// The command topic (geometry_msgs/msg/Twist).
    #[arg(long, default_value = "/cmd_vel")]
    cmd_topic: String,
    /// The DDS domain (default: `$ROS_DOMAIN_ID`, else 0).
    #[arg(long)]
    domain_id: Option<u16>,
    /// Stops after this many frames (0: never).
    #[arg(long, default_value_t = 0)]
    max_frames: u64,
    /// Stops after this many seconds without a frame, once one has come (0: never).
    #[arg(long, default_value_t = 0.0)]
    exit_idle_s: f64,
}

fn wall() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let config = a.node.config()?;
    let mut node = TrackingNode::new(config)?;
    let mut io = Ros2Io::open(&Ros2Config {
        domain_id: match a.domain_id {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(v) => v
                    .parse()
                    .map_err(|_| anyhow::anyhow!("ROS_DOMAIN_ID={v} is not a domain id"))?,
                Err(_) => 0,
            },
        },
        image_topic: a.image_topic.clone(),
        cmd_topic: a.cmd_topic.clone(),
        ..Ros2Config::default()
    })?;
    let mut link = match a.mavlink.config()? {
        Some(c) => Some(MavlinkLink::open(c)?),
        None => None,
    };
    let period =
        Duration::from_secs_f64(link.as_ref().map_or(0.05, |l| 1.0 / l.config().setpoint_hz));
    eprintln!(
        "tracking-node: {} on {} -> {}{}",
        node.config().controller,
        a.image_topic,
        a.cmd_topic,
        link.as_ref().map_or(String::new(), |l| format!(
            ", MAVLink to {}",
            l.config().target
        ))
    );
    let mut next_tick = Instant::now();
    let mut frames = 0u64;
    let mut holds = 0u64;
    let mut latencies = Vec::new();
    let mut last_log = None;
    let mut last_frame_at: Option<Instant> = None;
    let mut in_gap = false;
    loop {
        let wait = next_tick.saturating_duration_since(Instant::now());
        match io.next_image(wait.min(Duration::from_millis(10))) {
            Ok(Some(msg)) => {
                let arrived = Instant::now();
                let now = wall();
                last_frame_at = Some(arrived);
                let decision = msg
                    .view()
                    .and_then(|img| node.on_frame(&img, msg.header.stamp.seconds(), now));
                match decision {
                    Ok(d) => {
                        io.publish(d.command)?;
                        latencies.push(arrived.elapsed());
                        frames += 1;
                        holds += u64::from(d.hold.is_some());
                        in_gap = false;
                        log_change(&mut last_log, &d, now);
                    }
                    Err(e) => eprintln!("[{now:10.3}] frame refused: {e}"),
                }
                if a.max_frames > 0 && frames >= a.max_frames {
                    break;
                }
            }
            Ok(None) => {}
            Err(e) => eprintln!("[{:10.3}] {e}", wall()),
        }
        if Instant::now() >= next_tick {
            next_tick += period;
            let now = wall();
            let d = node.on_tick(now);
            if matches!(d.hold, Some(Hold::Gap { .. })) && !in_gap {
                // One zero Twist on entering the hold; MAVLink repeats it every tick.
                io.publish(d.command)?;
                in_gap = true;
                log_change(&mut last_log, &d, now);
            }
            if let Some(l) = &mut link {
                for p in l.poll() {
                    match p {
                        Ok(p) => {
                            if let Some(Message::Attitude(att)) = p.message {
                                // NED/FRD to the simulator's ENU/FLU.
                                node.set_attitude(
                                    att.roll as f64,
                                    -att.pitch as f64,
                                    std::f64::consts::FRAC_PI_2 - att.yaw as f64,
                                );
                            }
                        }
                        Err(e) => eprintln!("[{now:10.3}] MAVLink in: {e}"),
                    }
                }
                if l.send_command(d.command)? {
                    eprintln!(
                        "[{now:10.3}] hold: no ATTITUDE from the autopilot yet (local-ned needs its yaw)"
                    );
                }
            }
        }
        if a.exit_idle_s > 0.0
            && last_frame_at.is_some_and(|t| t.elapsed().as_secs_f64() > a.exit_idle_s)
        {
            break;
        }
    }
    println!(
        "frames={frames} holds={holds} latency_p50_ms={:.3} latency_p99_ms={:.3} latency_max_ms={:.3}{}",
        quantile(&latencies, 0.5).as_secs_f64() * 1e3,
        quantile(&latencies, 0.99).as_secs_f64() * 1e3,
        quantile(&latencies, 1.0).as_secs_f64() * 1e3,
        link.as_ref().map_or(String::new(), |l| format!(
            " mavlink_sent={} mavlink_rejected={}",
            l.sent, l.rejected
        ))
    );
    Ok(())
}
