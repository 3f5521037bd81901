//! MAVLink 2 framing and the messages the node speaks: [`Heartbeat`] (0) and
//! [`SetPositionTargetLocalNed`] (84) out, [`Heartbeat`] and [`Attitude`] (30) in.
//!
//! Written from the protocol's specification (common.xml, "MAVLink 2 packet format"):
//! `0xFD, len, incompat_flags, compat_flags, seq, sysid, compid, msgid (3 bytes LE),
//! payload, checksum`; the payload's fields are in wire order (by size, largest first),
//! little-endian, with trailing zero bytes cut; the checksum is CRC-16/MCRF4XX over every
//! byte after the start marker, then the message's CRC_EXTRA byte. Signed packets are not
//! produced; incoming ones are parsed with their signature skipped (not checked).

use crate::error::{Error, Result};

/// MAVLink 2's start-of-frame marker.
pub const STX_V2: u8 = 0xFD;
/// The incompatibility flag of a signed packet.
const SIGNED: u8 = 0x01;

/// `MAV_FRAME_LOCAL_NED`: north, east, down, fixed to the world (PX4's default for
/// velocity setpoints).
pub const MAV_FRAME_LOCAL_NED: u8 = 1;
/// `MAV_FRAME_BODY_NED`: forward, right, down relative to the vehicle's heading
/// (PX4 reads velocities in it).
pub const MAV_FRAME_BODY_NED: u8 = 8;
/// `MAV_FRAME_BODY_OFFSET_NED`: as `BODY_NED`, ArduPilot's frame for body velocities.
pub const MAV_FRAME_BODY_OFFSET_NED: u8 = 9;

/// `POSITION_TARGET_TYPEMASK` with every field ignored but `vx, vy, vz` and `yaw_rate`:
/// the bits of x, y, z (1, 2, 4), ax, ay, az (64, 128, 256) and yaw (1024) set.
pub const TYPE_MASK_VELOCITY_YAW_RATE: u16 = 0b0000_0101_1100_0111;

/// `MAV_TYPE_ONBOARD_CONTROLLER`.
pub const MAV_TYPE_ONBOARD_CONTROLLER: u8 = 18;
/// `MAV_AUTOPILOT_INVALID`: this component is not an autopilot.
pub const MAV_AUTOPILOT_INVALID: u8 = 8;
/// `MAV_STATE_ACTIVE`.
pub const MAV_STATE_ACTIVE: u8 = 4;
/// `MAV_COMP_ID_ONBOARD_COMPUTER`.
pub const MAV_COMP_ID_ONBOARD_COMPUTER: u8 = 191;

/// CRC-16/MCRF4XX (MAVLink's X.25 checksum) of `bytes`, continuing from `crc`.
pub fn crc_accumulate(mut crc: u16, bytes: &[u8]) -> u16 {
    for &b in bytes {
        let mut t = b ^ (crc & 0xff) as u8;
        t ^= t << 4;
        crc = (crc >> 8) ^ ((t as u16) << 8) ^ ((t as u16) << 3) ^ ((t as u16) >> 4);
    }
    crc
}

/// `HEARTBEAT` (id 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Heartbeat {
    /// `MAV_TYPE`.
    pub mav_type: u8,
    /// `MAV_AUTOPILOT`.
    pub autopilot: u8,
    /// `MAV_MODE_FLAG` bits.
    pub base_mode: u8,
    /// The autopilot's own mode number.
    pub custom_mode: u32,
    /// `MAV_STATE`.
    pub system_status: u8,
    /// 3 for MAVLink 1 and 2.
    pub mavlink_version: u8,
}

impl Heartbeat {
    /// An onboard controller's heartbeat (what the node sends once a second).
    pub fn onboard_controller() -> Self {
        Self {
            mav_type: MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MAV_AUTOPILOT_INVALID,
            base_mode: 0,
            custom_mode: 0,
            system_status: MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }
    }
}

/// `SET_POSITION_TARGET_LOCAL_NED` (id 84).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPositionTargetLocalNed {
    /// Milliseconds since the sender's start.
    pub time_boot_ms: u32,
    /// Position, m (ignored under [`TYPE_MASK_VELOCITY_YAW_RATE`]).
    pub position: [f32; 3],
    /// Velocity `vx, vy, vz` in `coordinate_frame`, m/s.
    pub velocity: [f32; 3],
    /// Acceleration, m/s^2 (ignored).
    pub acceleration: [f32; 3],
    /// Yaw, rad (ignored).
    pub yaw: f32,
    /// Yaw rate, rad/s, positive clockwise seen from above (NED's z is down).
    pub yaw_rate: f32,
    /// `POSITION_TARGET_TYPEMASK`.
    pub type_mask: u16,
    /// The autopilot's system id.
    pub target_system: u8,
    /// The autopilot's component id.
    pub target_component: u8,
    /// `MAV_FRAME`.
    pub coordinate_frame: u8,
}

/// `ATTITUDE` (id 30): the autopilot's attitude estimate, NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Milliseconds since the autopilot's start.
    pub time_boot_ms: u32,
    /// Roll, rad.
    pub roll: f32,
    /// Pitch, rad.
    pub pitch: f32,
    /// Yaw from north, clockwise, rad.
    pub yaw: f32,
    /// Roll rate, rad/s.
    pub rollspeed: f32,
    /// Pitch rate, rad/s.
    pub pitchspeed: f32,
    /// Yaw rate, rad/s.
    pub yawspeed: f32,
}

/// A message the node reads or writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// Id 0.
    Heartbeat(Heartbeat),
    /// Id 30.
    Attitude(Attitude),
    /// Id 84.
    SetPositionTargetLocalNed(SetPositionTargetLocalNed),
}

/// The id, the full (untruncated) payload length and CRC_EXTRA of each message known.
const KNOWN: [(u32, usize, u8); 3] = [(0, 9, 50), (30, 28, 39), (84, 53, 143)];

fn known(id: u32) -> Option<(usize, u8)> {
    KNOWN.iter().find(|k| k.0 == id).map(|k| (k.1, k.2))
}

impl Message {
    /// The message id.
    pub fn id(&self) -> u32 {
        match self {
            Self::Heartbeat(_) => 0,
            Self::Attitude(_) => 30,
            Self::SetPositionTargetLocalNed(_) => 84,
        }
    }

    /// The payload in wire order, untruncated.
    fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(53);
        match self {
            Self::Heartbeat(h) => {
                p.extend_from_slice(&h.custom_mode.to_le_bytes());
                p.extend_from_slice(&[
                    h.mav_type,
                    h.autopilot,
                    h.base_mode,
                    h.system_status,
                    h.mavlink_version,
                ]);
            }
            Self::Attitude(a) => {
                p.extend_from_slice(&a.time_boot_ms.to_le_bytes());
                for v in [
                    a.roll,
                    a.pitch,
                    a.yaw,
                    a.rollspeed,
                    a.pitchspeed,
                    a.yawspeed,
                ] {
                    p.extend_from_slice(&v.to_le_bytes());
                }
            }
            Self::SetPositionTargetLocalNed(s) => {
                p.extend_from_slice(&s.time_boot_ms.to_le_bytes());
                for v in s
                    .position
                    .iter()
                    .chain(&s.velocity)
                    .chain(&s.acceleration)
                    .chain([&s.yaw, &s.yaw_rate])
                {
                    p.extend_from_slice(&v.to_le_bytes());
                }
                p.extend_from_slice(&s.type_mask.to_le_bytes());
                p.extend_from_slice(&[s.target_system, s.target_component, s.coordinate_frame]);
            }
        }
        p
    }

    /// The message from a payload (zero-extended to its full length, as MAVLink 2 cuts
    /// trailing zeros); `None` for an id not known here.
    fn from_payload(id: u32, p: &[u8]) -> Option<Self> {
        let (len, _) = known(id)?;
        let mut b = p.to_vec();
        b.resize(len, 0);
        let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let f32_at = |o: usize| f32::from_bits(u32_at(o));
        Some(match id {
            0 => Self::Heartbeat(Heartbeat {
                custom_mode: u32_at(0),
                mav_type: b[4],
                autopilot: b[5],
                base_mode: b[6],
                system_status: b[7],
                mavlink_version: b[8],
            }),
            30 => Self::Attitude(Attitude {
                time_boot_ms: u32_at(0),
                roll: f32_at(4),
                pitch: f32_at(8),
                yaw: f32_at(12),
                rollspeed: f32_at(16),
                pitchspeed: f32_at(20),
                yawspeed: f32_at(24),
            }),
            _ => Self::SetPositionTargetLocalNed(SetPositionTargetLocalNed {
                time_boot_ms: u32_at(0),
                position: [f32_at(4), f32_at(8), f32_at(12)],
                velocity: [f32_at(16), f32_at(20), f32_at(24)],
                acceleration: [f32_at(28), f32_at(32), f32_at(36)],
                yaw: f32_at(40),
                yaw_rate: f32_at(44),
                type_mask: u16::from_le_bytes([b[48], b[49]]),
                target_system: b[50],
                target_component: b[51],
                coordinate_frame: b[52],
            }),
        })
    }

    /// The MAVLink 2 packet of this message from `sysid`/`compid` with sequence `seq`.
    pub fn encode(&self, seq: u8, sysid: u8, compid: u8) -> Vec<u8> {
        let mut payload = self.payload();
        // MAVLink 2 cuts trailing zero bytes, keeping at least one.
        while payload.len() > 1 && payload.last() == Some(&0) {
            payload.pop();
        }
        let id = self.id();
        let mut out = Vec::with_capacity(12 + payload.len());
        out.extend_from_slice(&[STX_V2, payload.len() as u8, 0, 0, seq, sysid, compid]);
        out.extend_from_slice(&id.to_le_bytes()[..3]);
        out.extend_from_slice(&payload);
        let extra = known(id).map_or(0, |k| k.1);
        let crc = crc_accumulate(crc_accumulate(0xffff, &out[1..]), &[extra]);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }
}

/// One packet read from a datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    /// The sender's sequence number.
    pub seq: u8,
    /// The sender's system id.
    pub sysid: u8,
    /// The sender's component id.
    pub compid: u8,
    /// The message id.
    pub msgid: u32,
    /// The message, if its id is one read here (its checksum then checked).
    pub message: Option<Message>,
}

/// Every MAVLink 2 packet in `buf` (a UDP datagram may hold several), in order. A packet
/// that is cut short, has a bad checksum or does not start with the MAVLink 2 marker is an
/// error naming what is wrong; a packet of an id not read here is returned without its
/// message (its checksum cannot be checked without its CRC_EXTRA).
pub fn parse(buf: &[u8]) -> Result<Vec<Packet>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < buf.len() {
        let rest = &buf[i..];
        if rest[0] != STX_V2 {
            return Err(Error::Mavlink(format!(
                "byte {i} is {:#04x}, not the MAVLink 2 start marker 0xfd (MAVLink 1 is not read)",
                rest[0]
            )));
        }
        if rest.len() < 12 {
            return Err(Error::Mavlink(format!(
                "{} bytes at {i}: shorter than a header and checksum",
                rest.len()
            )));
        }
        let len = rest[1] as usize;
        let signed = rest[2] & SIGNED != 0;
        let total = 10 + len + 2 + if signed { 13 } else { 0 };
        if rest.len() < total {
            return Err(Error::Mavlink(format!(
                "packet at {i} says {len} payload bytes but only {} bytes follow",
                rest.len()
            )));
        }
        let msgid = u32::from_le_bytes([rest[7], rest[8], rest[9], 0]);
        let payload = &rest[10..10 + len];
        let got = u16::from_le_bytes([rest[10 + len], rest[11 + len]]);
        let message = match known(msgid) {
            Some((full, extra)) => {
                if len > full {
                    return Err(Error::Mavlink(format!(
                        "message {msgid} with {len} payload bytes (at most {full})"
                    )));
                }
                let want = crc_accumulate(crc_accumulate(0xffff, &rest[1..10 + len]), &[extra]);
                if want != got {
                    return Err(Error::Mavlink(format!(
                        "message {msgid}: checksum {got:#06x}, computed {want:#06x}"
                    )));
                }
                Message::from_payload(msgid, payload)
            }
            None => None,
        };
        out.push(Packet {
            seq: rest[4],
            sysid: rest[5],
            compid: rest[6],
            msgid,
            message,
        });
        i += total;
    }
    Ok(out)
}
