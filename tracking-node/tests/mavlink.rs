//! MAVLink 2 framing against packets pymavlink 2.4.50 (common dialect) packed for the same
//! fields, and the parser's refusals.

use tracking_node::mavlink::{
    self, Attitude, Heartbeat, Message, SetPositionTargetLocalNed, TYPE_MASK_VELOCITY_YAW_RATE,
};

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

const HEARTBEAT: &str = "fd0900000001bf000000000000001208000403aec6";
const SETPOINT: &str = "fd3500000101bf540000d20400000000000000000000000000000000003f000080be0000000000000000000000000000000000000000cdccccbdc7050101018361";
const ATTITUDE: &str =
    "fd1c00000701011e0000881300000ad7233c0ad7a3bc3333333f0000000000000000cdcc4c3dc06f";

fn setpoint() -> SetPositionTargetLocalNed {
    SetPositionTargetLocalNed {
        time_boot_ms: 1234,
        position: [0.0; 3],
        velocity: [0.5, -0.25, 0.0],
        acceleration: [0.0; 3],
        yaw: 0.0,
        yaw_rate: -0.1,
        type_mask: TYPE_MASK_VELOCITY_YAW_RATE,
        target_system: 1,
        target_component: 1,
        coordinate_frame: 1,
    }
}

#[test]
fn packets_are_byte_for_byte_pymavlinks() {
    let hb = Message::Heartbeat(Heartbeat::onboard_controller()).encode(0, 1, 191);
    assert_eq!(hb, hex(HEARTBEAT));
    let sp = Message::SetPositionTargetLocalNed(setpoint()).encode(1, 1, 191);
    assert_eq!(sp, hex(SETPOINT));
}

#[test]
fn pymavlinks_packets_parse() {
    let mut buf = hex(ATTITUDE);
    buf.extend(hex(SETPOINT));
    let p = mavlink::parse(&buf).unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(
        (p[0].seq, p[0].sysid, p[0].compid, p[0].msgid),
        (7, 1, 1, 30)
    );
    let Some(Message::Attitude(Attitude {
        yaw, time_boot_ms, ..
    })) = p[0].message
    else {
        panic!("{:?}", p[0])
    };
    assert_eq!(time_boot_ms, 5000);
    assert!((yaw - 0.7).abs() < 1e-7);
    assert_eq!(
        p[1].message,
        Some(Message::SetPositionTargetLocalNed(setpoint()))
    );
}

#[test]
fn trailing_zeros_are_cut_and_restored() {
    // A setpoint whose last fields are zero: MAVLink 2 sends a shorter payload.
    let mut s = setpoint();
    s.target_system = 0;
    s.target_component = 0;
    s.coordinate_frame = 0;
    let bytes = Message::SetPositionTargetLocalNed(s).encode(3, 1, 191);
    assert!(bytes[1] < 53, "payload {} bytes", bytes[1]);
    let p = mavlink::parse(&bytes).unwrap();
    assert_eq!(p[0].message, Some(Message::SetPositionTargetLocalNed(s)));
}

#[test]
fn malformed_packets_are_typed_errors() {
    let good = hex(SETPOINT);
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("flipped payload bit", {
            let mut b = good.clone();
            b[20] ^= 0x10;
            b
        }),
        ("cut short", good[..good.len() - 5].to_vec()),
        ("MAVLink 1 marker", {
            let mut b = good.clone();
            b[0] = 0xFE;
            b
        }),
        ("too short for a header", vec![0xFD, 0x01, 0x00]),
        ("garbage", b"\xfd\x05\x00\x00garbage".to_vec()),
    ];
    for (what, b) in cases {
        assert!(
            matches!(mavlink::parse(&b), Err(tracking_node::Error::Mavlink(_))),
            "{what}"
        );
    }
}

#[test]
fn an_unknown_message_is_returned_without_a_body() {
    // SYS_STATUS (id 1) from pymavlink's framing: parsed as a packet, not read.
    let mut b = vec![0xFD, 2, 0, 0, 9, 1, 1, 1, 0, 0, 0xAA, 0xBB];
    b.extend([0x12, 0x34]);
    let p = mavlink::parse(&b).unwrap();
    assert_eq!((p[0].msgid, p[0].message), (1, None));
}
