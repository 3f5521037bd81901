//! Validation against RotorPy: replaying its reference trajectory must match position within
//! 1 mm and attitude within 1e-4 rad over the whole run.

use quad_dynamics::QuadParams;
use quad_dynamics::reference::ReferenceTrajectory;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

#[test]
fn replay_matches_rotorpy_within_bounds() {
    let traj =
        ReferenceTrajectory::from_path(format!("{DATA}/rotorpy_reference_traj.json")).unwrap();
    let params = QuadParams::from_path(format!("{DATA}/rotorpy_crazyflie_params.json")).unwrap();
    assert!(!traj.aero);
    // The shipped default substep (2 ms) and a coarse one (10 ms) both pass the bounds.
    for substep in [0.002, 0.01] {
        let e = traj.replay(&params, substep).unwrap();
        assert_eq!(e.samples, traj.samples.len());
        assert!(
            e.max_pos_err_m < 1e-3,
            "substep {substep}: position error {} m",
            e.max_pos_err_m
        );
        assert!(
            e.max_att_err_rad < 1e-4,
            "substep {substep}: attitude error {} rad",
            e.max_att_err_rad
        );
    }
    // At the default substep the match is far tighter than the bound.
    let e = traj.replay(&params, 0.002).unwrap();
    assert!(e.max_pos_err_m < 1e-8, "{}", e.max_pos_err_m);
    assert!(e.max_att_err_rad < 1e-8, "{}", e.max_att_err_rad);
}

#[test]
fn the_reference_actually_moves() {
    // Guards against a vacuous comparison: the trajectory climbs, yaws and descends.
    let traj =
        ReferenceTrajectory::from_path(format!("{DATA}/rotorpy_reference_traj.json")).unwrap();
    let z: Vec<f64> = traj.samples.iter().map(|s| s.state.x[2]).collect();
    let span =
        z.iter().cloned().fold(f64::MIN, f64::max) - z.iter().cloned().fold(f64::MAX, f64::min);
    assert!(span > 0.1, "z span {span}");
    let last = traj.samples.last().unwrap().state.to_state();
    assert!(last.attitude.angle() > 0.5);
}

#[test]
fn a_corrupt_trajectory_is_a_typed_error() {
    let err = ReferenceTrajectory::from_json_str("{\"dt_s\": 0.01}").unwrap_err();
    assert!(matches!(err, quad_dynamics::Error::Parse { .. }), "{err}");
    let err = ReferenceTrajectory::from_path("/nonexistent/traj.json").unwrap_err();
    assert!(matches!(err, quad_dynamics::Error::Io { .. }), "{err}");
}
