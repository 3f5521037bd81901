//! [`MavlinkLink`]: the node's commands to a PX4- or ArduPilot-style autopilot over UDP as
//! a steady stream of velocity and yaw-rate setpoints with a heartbeat, in the frame the
//! autopilot expects ([`VelocityFrame`]).
//!
//! What the autopilot needs (PX4's offboard mode; ArduPilot's Guided mode likewise):
//! a setpoint stream of at least 2 Hz before the mode may be entered, which fails safe when
//! the stream stops; velocity setpoints in NED (north, east, down), yaw rate in rad/s,
//! positive clockwise seen from above. The node's command is body-frame with its yaw rate
//! counter-clockwise-positive (ROS's convention), so the link negates the yaw rate and, in
//! [`VelocityFrame::LocalNed`], rotates the forward speed by the autopilot's own yaw from
//! its `ATTITUDE` messages. Entering offboard or guided mode and arming are left to the
//! operator.

use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::limits::Command;
use crate::mavlink::{
    self, Heartbeat, MAV_COMP_ID_ONBOARD_COMPUTER, MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED,
    MAV_FRAME_LOCAL_NED, Message, Packet, SetPositionTargetLocalNed, TYPE_MASK_VELOCITY_YAW_RATE,
};

/// The frame velocity setpoints are sent in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VelocityFrame {
    /// `MAV_FRAME_LOCAL_NED` (PX4's usual choice): the forward speed rotated by the yaw
    /// the autopilot reports; until it has reported one, only holds are sent.
    #[default]
    LocalNed,
    /// `MAV_FRAME_BODY_NED` (PX4): forward along the heading, no rotation.
    BodyNed,
    /// `MAV_FRAME_BODY_OFFSET_NED` (ArduPilot's frame for body velocities).
    BodyOffsetNed,
}

impl VelocityFrame {
    /// The `MAV_FRAME` number.
    pub fn mav_frame(self) -> u8 {
        match self {
            Self::LocalNed => MAV_FRAME_LOCAL_NED,
            Self::BodyNed => MAV_FRAME_BODY_NED,
            Self::BodyOffsetNed => MAV_FRAME_BODY_OFFSET_NED,
        }
    }
}

impl std::str::FromStr for VelocityFrame {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "local-ned" => Ok(Self::LocalNed),
            "body-ned" => Ok(Self::BodyNed),
            "body-offset-ned" => Ok(Self::BodyOffsetNed),
            _ => Err(Error::Config(format!(
                "velocity frame `{s}` (one of local-ned, body-ned, body-offset-ned)"
            ))),
        }
    }
}

/// Where and how the link talks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MavlinkConfig {
    /// The autopilot's address, `host:port` (PX4 SITL listens for offboard APIs on 14540,
    /// a ground link on 14550).
    pub target: String,
    /// The local address to bind (`0.0.0.0:0`: any port).
    pub bind: String,
    /// The setpoints' frame.
    pub frame: VelocityFrame,
    /// This component's system id (a companion computer uses its vehicle's).
    pub sysid: u8,
    /// This component's id (`MAV_COMP_ID_ONBOARD_COMPUTER`, 191).
    pub compid: u8,
    /// The autopilot's system id.
    pub target_system: u8,
    /// The autopilot's component id.
    pub target_component: u8,
    /// Setpoints per second (PX4 needs more than 2).
    pub setpoint_hz: f64,
    /// Heartbeats per second.
    pub heartbeat_hz: f64,
}

impl Default for MavlinkConfig {
    fn default() -> Self {
        Self {
            target: "127.0.0.1:14540".into(),
            bind: "0.0.0.0:0".into(),
            frame: VelocityFrame::LocalNed,
            sysid: 1,
            compid: MAV_COMP_ID_ONBOARD_COMPUTER,
            target_system: 1,
            target_component: 1,
            setpoint_hz: 20.0,
            heartbeat_hz: 1.0,
        }
    }
}

impl MavlinkConfig {
    /// Rates finite and above the autopilot's minimum, or an error naming the setting.
    pub fn validate(&self) -> Result<()> {
        if !(self.setpoint_hz.is_finite() && self.setpoint_hz > 2.0 && self.setpoint_hz <= 1000.0) {
            return Err(Error::Config(format!(
                "mavlink.setpoint_hz = {} (must be in (2, 1000]: PX4 leaves offboard below 2 Hz)",
                self.setpoint_hz
            )));
        }
        if !(self.heartbeat_hz.is_finite() && self.heartbeat_hz > 0.0 && self.heartbeat_hz <= 100.0)
        {
            return Err(Error::Config(format!(
                "mavlink.heartbeat_hz = {} (must be in (0, 100])",
                self.heartbeat_hz
            )));
        }
        Ok(())
    }
}

/// The setpoint for `command` in `frame`; `yaw_ned` is the autopilot's yaw (rad from
/// north, clockwise), needed by [`VelocityFrame::LocalNed`]. Without it a non-zero command
/// in that frame becomes a hold (zero velocity is the same in every frame), flagged by the
/// second value.
pub fn setpoint(
    command: Command,
    frame: VelocityFrame,
    yaw_ned: Option<f64>,
    time_boot_ms: u32,
    target: (u8, u8),
) -> (SetPositionTargetLocalNed, bool) {
    let c = if command.is_finite() {
        command
    } else {
        Command::HOLD
    };
    let (velocity, yaw_rate, held) = match (frame, yaw_ned) {
        (VelocityFrame::LocalNed, Some(yaw)) => (
            [
                (c.forward * yaw.cos()) as f32,
                (c.forward * yaw.sin()) as f32,
                0.0,
            ],
            -c.yaw_rate as f32,
            false,
        ),
        (VelocityFrame::LocalNed, None) => ([0.0; 3], 0.0, c != Command::HOLD),
        _ => ([c.forward as f32, 0.0, 0.0], -c.yaw_rate as f32, false),
    };
    (
        SetPositionTargetLocalNed {
            time_boot_ms,
            position: [0.0; 3],
            velocity,
            acceleration: [0.0; 3],
            yaw: 0.0,
            yaw_rate,
            type_mask: TYPE_MASK_VELOCITY_YAW_RATE,
            target_system: target.0,
            target_component: target.1,
            coordinate_frame: frame.mav_frame(),
        },
        held,
    )
}

/// A UDP link to the autopilot.
#[derive(Debug)]
pub struct MavlinkLink {
    config: MavlinkConfig,
    socket: UdpSocket,
    target: SocketAddr,
    seq: u8,
    start: Instant,
    next_heartbeat: Instant,
    yaw: Option<f64>,
    /// Packets sent.
    pub sent: u64,
    /// Incoming datagrams refused as malformed.
    pub rejected: u64,
}

impl MavlinkLink {
    /// Binds the local socket (non-blocking) and resolves the target.
    pub fn open(config: MavlinkConfig) -> Result<Self> {
        config.validate()?;
        let socket = UdpSocket::bind(&config.bind)
            .map_err(|e| Error::io(format!("binding {}", config.bind), e))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| Error::io("making the socket non-blocking", e))?;
        let target = std::net::ToSocketAddrs::to_socket_addrs(&config.target)
            .map_err(|e| Error::io(format!("resolving {}", config.target), e))?
            .next()
            .ok_or_else(|| {
                Error::Config(format!(
                    "mavlink.target {} resolves to nothing",
                    config.target
                ))
            })?;
        let now = Instant::now();
        Ok(Self {
            config,
            socket,
            target,
            seq: 0,
            start: now,
            next_heartbeat: now,
            yaw: None,
            sent: 0,
            rejected: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MavlinkConfig {
        &self.config
    }

    /// The autopilot's last reported yaw, rad (NED).
    pub fn yaw(&self) -> Option<f64> {
        self.yaw
    }

    /// The local address.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| Error::io("reading the local address", e))
    }

    fn send(&mut self, m: &Message) -> Result<()> {
        let bytes = m.encode(self.seq, self.config.sysid, self.config.compid);
        self.seq = self.seq.wrapping_add(1);
        self.socket
            .send_to(&bytes, self.target)
            .map_err(|e| Error::io(format!("sending to {}", self.target), e))?;
        self.sent += 1;
        Ok(())
    }

    /// Sends the setpoint of `command` (and a heartbeat when one is due). Returns whether
    /// the command had to be held for want of the autopilot's yaw.
    pub fn send_command(&mut self, command: Command) -> Result<bool> {
        let now = Instant::now();
        if now >= self.next_heartbeat {
            self.send(&Message::Heartbeat(Heartbeat::onboard_controller()))?;
            self.next_heartbeat =
                now + std::time::Duration::from_secs_f64(1.0 / self.config.heartbeat_hz);
        }
        let ms = now
            .duration_since(self.start)
            .as_millis()
            .min(u32::MAX as u128) as u32;
        let (sp, held) = setpoint(
            command,
            self.config.frame,
            self.yaw,
            ms,
            (self.config.target_system, self.config.target_component),
        );
        self.send(&Message::SetPositionTargetLocalNed(sp))?;
        Ok(held)
    }

    /// Reads every datagram waiting: the autopilot's `ATTITUDE` updates the yaw; a malformed
    /// datagram is counted and returned as an error among the results (the link goes on).
    pub fn poll(&mut self) -> Vec<Result<Packet>> {
        let mut out = Vec::new();
        let mut buf = [0u8; 2048];
        loop {
            match self.socket.recv_from(&mut buf) {
                Ok((n, _)) => match mavlink::parse(&buf[..n]) {
                    Ok(packets) => {
                        for p in packets {
                            if let Some(Message::Attitude(a)) = p.message
                                && p.sysid == self.config.target_system
                                && a.yaw.is_finite()
                            {
                                self.yaw = Some(a.yaw as f64);
                            }
                            out.push(Ok(p));
                        }
                    }
                    Err(e) => {
                        self.rejected += 1;
                        out.push(Err(e));
                    }
                },
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) => {
                    out.push(Err(Error::io("receiving", e)));
                    break;
                }
            }
        }
        out
    }
}
