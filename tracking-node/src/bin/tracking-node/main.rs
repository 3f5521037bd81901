//! `tracking-node`: flies a registered camera-only controller on live frames. One module
//! per subcommand, each with its `Args` and `run`.

mod frames;
mod output;
#[cfg(feature = "ros2")]
mod ros2;
mod sim;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "tracking-node",
    version,
    about = "Runs a trained active-tracking controller on camera frames: ROS 2 and MAVLink out"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The node in closed loop with the simulator: episodes of a scenario flown through
    /// the node's whole pipeline, scored as `tracking-bench` scores them, with the
    /// frame-to-command latency (p50, p99).
    Sim(sim::Args),
    /// Runs the node over a folder of PNG frames and writes one command per frame (CSV).
    Frames(frames::Args),
    /// The live node: `sensor_msgs/msg/Image` in, `geometry_msgs/msg/Twist` out (and
    /// MAVLink setpoints with `--mavlink`).
    #[cfg(feature = "ros2")]
    Ros2(ros2::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Sim(a) => sim::run(&a),
        Command::Frames(a) => frames::run(&a),
        #[cfg(feature = "ros2")]
        Command::Ros2(a) => ros2::run(&a),
    }
}
