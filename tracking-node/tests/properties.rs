//! The node's invariants, property-tested: every command within the limits and, after the
//! first, slewed no faster than they allow, holds immediate; preprocessing exact for integer enlargements
//! and channel orders; setpoints that keep the speed and flip the yaw rate's sign.

use proptest::prelude::*;
use tracking_node::autopilot::setpoint;
use tracking_node::mavlink::{self, Message};
use tracking_node::{Command, Encoding, ImageRef, Limiter, Limits, Preprocessor, VelocityFrame};

fn finite_or_not() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -100.0..100.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

proptest! {
    #[test]
    fn commands_stay_within_the_limits(
        targets in prop::collection::vec((finite_or_not(), finite_or_not(), 0.0..0.5f64, any::<bool>()), 1..60),
        max_speed in 0.1..5.0f64, max_yaw in 0.05..2.0f64, acc in 0.1..10.0f64, yacc in 0.1..10.0f64,
    ) {
        let limits = Limits { max_speed, max_yaw_rate: max_yaw, max_accel: acc, max_yaw_accel: yacc };
        let mut l = Limiter::new(limits).unwrap();
        let mut t = 0.0;
        let mut prev = Command::HOLD;
        let mut timed = false;
        for (f, y, dt, hold) in targets {
            t += dt;
            let c = if hold { l.hold(t) } else { l.apply(Command { forward: f, yaw_rate: y }, t) };
            prop_assert!(c.is_finite());
            prop_assert!(c.forward.abs() <= max_speed + 1e-12 && c.yaw_rate.abs() <= max_yaw + 1e-12);
            if hold || !(f.is_finite() && y.is_finite()) {
                prop_assert_eq!(c, Command::HOLD);
            } else if timed {
                prop_assert!((c.forward - prev.forward).abs() <= acc * dt + 1e-9);
                prop_assert!((c.yaw_rate - prev.yaw_rate).abs() <= yacc * dt + 1e-9);
            }
            prev = c;
            timed = true;
        }
    }

    #[test]
    fn an_integer_enlargement_in_any_order_gives_the_frame_back(
        k in 1u32..5, seed in any::<u64>(), order in 0usize..4, pad in 0u32..8,
    ) {
        let enc = [Encoding::Rgb8, Encoding::Bgr8, Encoding::Rgba8, Encoding::Bgra8][order];
        let rgb: Vec<u8> = (0..64 * 64 * 3u64)
            .map(|i| ((i.wrapping_mul(2654435761) ^ seed) >> 7) as u8)
            .collect();
        let ch = enc.channels();
        let [ro, go, bo] = enc.rgb_offsets();
        let (w, h) = (64 * k, 64 * k);
        let step = w * ch as u32 + pad;
        let mut data = vec![7u8; (step * h) as usize];
        for y in 0..h as usize {
            for x in 0..w as usize {
                let s = &rgb[((y / k as usize) * 64 + x / k as usize) * 3..][..3];
                let d = &mut data[y * step as usize + x * ch..][..ch];
                d[ro] = s[0]; d[go] = s[1]; d[bo] = s[2];
            }
        }
        let mut p = Preprocessor::new(&cam_render::CameraConfig::default(), None).unwrap();
        let mut out = cam_render::Frame::new(64, 64);
        p.run(&ImageRef { width: w, height: h, step, encoding: enc, data: &data }, &mut out).unwrap();
        prop_assert_eq!(out.rgb, rgb);
    }

    #[test]
    fn a_uniform_image_of_any_size_and_field_of_view_stays_uniform(
        w in 64u32..400, extra_h in 0u32..200, hfov in 60.0..150.0f64, v in any::<[u8; 3]>(),
    ) {
        let mut p = Preprocessor::new(&cam_render::CameraConfig::default(), Some(hfov)).unwrap();
        let h = w + extra_h;
        let data: Vec<u8> = (0..w * h).flat_map(|_| v).collect();
        let mut out = cam_render::Frame::new(64, 64);
        p.run(&ImageRef::packed(w, h, Encoding::Rgb8, &data), &mut out).unwrap();
        prop_assert!(out.rgb.chunks(3).all(|px| px == v));
    }

    #[test]
    fn a_buffer_too_short_for_its_sizes_is_refused(w in 1u32..100, h in 1u32..100, cut in 1usize..50) {
        let mut p = Preprocessor::new(&cam_render::CameraConfig::default(), None).unwrap();
        let n = (w * h * 3) as usize;
        let data = vec![0u8; n.saturating_sub(cut)];
        let mut out = cam_render::Frame::new(64, 64);
        let before = out.rgb.clone();
        prop_assert!(p.run(&ImageRef::packed(w, h, Encoding::Rgb8, &data), &mut out).is_err());
        prop_assert_eq!(out.rgb, before);
    }

    #[test]
    fn setpoints_keep_the_speed_and_flip_the_yaw_rate(
        f in -3.0..3.0f64, y in -2.0..2.0f64, yaw in -7.0..7.0f64, frame in 0usize..3,
    ) {
        let frame = [VelocityFrame::LocalNed, VelocityFrame::BodyNed, VelocityFrame::BodyOffsetNed][frame];
        let (sp, held) = setpoint(Command { forward: f, yaw_rate: y }, frame, Some(yaw), 0, (1, 1));
        prop_assert!(!held);
        let speed = (sp.velocity[0] as f64).hypot(sp.velocity[1] as f64);
        prop_assert!((speed - f.abs()).abs() < 1e-5);
        prop_assert_eq!(sp.velocity[2], 0.0);
        prop_assert!((sp.yaw_rate as f64 + y).abs() < 1e-6);
        if frame == VelocityFrame::LocalNed && f.abs() > 1e-3 {
            let heading = (sp.velocity[1] as f64 * f.signum()).atan2(sp.velocity[0] as f64 * f.signum());
            let d = (heading - yaw).rem_euclid(std::f64::consts::TAU);
            prop_assert!(!(1e-4..=std::f64::consts::TAU - 1e-4).contains(&d));
        }
        // Without the autopilot's yaw, LOCAL_NED sends a hold.
        let (sp, held) = setpoint(Command { forward: f, yaw_rate: y }, VelocityFrame::LocalNed, None, 0, (1, 1));
        prop_assert_eq!(sp.velocity, [0.0; 3]);
        prop_assert_eq!(sp.yaw_rate, 0.0);
        prop_assert_eq!(held, f != 0.0 || y != 0.0);
        let bytes = Message::SetPositionTargetLocalNed(sp).encode(0, 1, 191);
        prop_assert_eq!(mavlink::parse(&bytes).unwrap()[0].message, Some(Message::SetPositionTargetLocalNed(sp)));
    }

    #[test]
    fn the_parser_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = mavlink::parse(&bytes);
        let mut b = vec![0xFD];
        b.extend(&bytes);
        let _ = mavlink::parse(&b);
    }
}
