//! Step responses of the cascaded controller: forward speed, yaw rate and altitude.
//!
//! ```text
//! cargo run --release -p quad-pid --example step_response [-- --preset crazyflie] [-- OUT_DIR]
//! ```
//!
//! Prints rise time (10-90%), time to 90%, overshoot and 2% settling time of each step and
//! writes `OUT_DIR/step_response_<preset>.png` (default `out/`).

use plotters::prelude::*;
use quad_dynamics::prelude::*;
use quad_pid::{CascadedController, Controller, Setpoint, StateEstimate, StepMetrics};

const DT: f64 = 0.002;

struct Run {
    t: Vec<f64>,
    forward: Vec<f64>,
    yaw_rate: Vec<f64>,
    altitude: Vec<f64>,
}

/// Hovers for 1 s, then applies `sp` for `duration` seconds.
fn run(
    params: &QuadParams,
    sp: Setpoint,
    duration: f64,
) -> Result<Run, Box<dyn std::error::Error>> {
    let mut quad = Quadrotor::hovering(params.clone(), Vec3::new(0.0, 0.0, 2.0))?;
    let mut ctrl = CascadedController::new(params)?;
    let mut r = Run {
        t: vec![],
        forward: vec![],
        yaw_rate: vec![],
        altitude: vec![],
    };
    let n = ((1.0 + duration) / DT) as usize;
    for i in 0..n {
        let t = i as f64 * DT;
        let setpoint = if t < 1.0 { Setpoint::default() } else { sp };
        let cmd = ctrl.update(&StateEstimate::from_state(quad.state()), &setpoint, DT)?;
        quad.step(&cmd, DT)?;
        let s = quad.state();
        let fwd = s.attitude * Vec3::x();
        let heading = Vec3::new(fwd.x, fwd.y, 0.0).normalize();
        r.t.push(t + DT - 1.0);
        r.forward.push(s.velocity.dot(&heading));
        r.yaw_rate.push((s.attitude * s.body_rates).z);
        r.altitude.push(s.position.z);
    }
    Ok(r)
}

fn metrics(t: &[f64], y: &[f64], from: f64, to: f64) -> StepMetrics {
    let s: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(t, _)| **t >= 0.0)
        .map(|(a, b)| (*a, *b))
        .collect();
    StepMetrics::compute(&s, from, to, 0.02)
}

fn fmt(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{v:.3} s"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut preset = "hummingbird".to_string();
    let mut out = std::path::PathBuf::from("out");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--preset" {
            preset = args.next().ok_or("--preset needs a name")?;
        } else {
            out = a.into();
        }
    }
    std::fs::create_dir_all(&out)?;
    let params = QuadParams::preset(&preset)?;
    let fwd = run(&params, Setpoint::new(0.8, 0.0), 6.0)?;
    let yaw = run(&params, Setpoint::new(0.0, 0.1), 6.0)?;
    let alt = run(
        &params,
        Setpoint {
            altitude: 2.5,
            ..Setpoint::default()
        },
        6.0,
    )?;
    let rows = [
        (
            "forward speed 0 -> 0.8 m/s",
            metrics(&fwd.t, &fwd.forward, 0.0, 0.8),
        ),
        (
            "yaw rate 0 -> 0.1 rad/s",
            metrics(&yaw.t, &yaw.yaw_rate, 0.0, 0.1),
        ),
        (
            "altitude 2 -> 2.5 m",
            metrics(&alt.t, &alt.altitude, 2.0, 2.5),
        ),
    ];
    println!("vehicle: {}", params.name);
    println!("| step | rise (10-90%) | time to 90% | overshoot | settling (2%) | steady state |");
    println!("|---|---|---|---|---|---|");
    for (name, m) in &rows {
        println!(
            "| {name} | {} | {} | {:.1}% | {} | {:.4} |",
            fmt(m.rise_time),
            fmt(m.time_to_90),
            100.0 * m.overshoot,
            fmt(m.settling_time),
            m.steady_state
        );
    }
    let alt_dev = fwd
        .t
        .iter()
        .zip(&fwd.altitude)
        .filter(|(t, _)| **t >= 0.0)
        .map(|(_, z)| (z - 2.0).abs())
        .fold(0.0, f64::max);
    println!(
        "largest altitude deviation during the forward step: {:.4} m",
        alt_dev
    );
    let path = out.join(format!("step_response_{preset}.png"));
    plot(&path, &fwd, &yaw, &alt)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn plot(
    path: &std::path::Path,
    fwd: &Run,
    yaw: &Run,
    alt: &Run,
) -> Result<(), Box<dyn std::error::Error>> {
    let font = register_font();
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((3, 1));
    let specs: [(&str, &Run, &[f64], f64, f64); 3] = [
        (
            "forward speed [m/s], step to 0.8",
            fwd,
            &fwd.forward,
            0.0,
            0.8,
        ),
        (
            "yaw rate [rad/s], step to 0.1",
            yaw,
            &yaw.yaw_rate,
            0.0,
            0.1,
        ),
        ("altitude [m], step to 2.5", alt, &alt.altitude, 2.0, 2.5),
    ];
    for (area, (title, run, y, from, to)) in panels.iter().zip(specs) {
        let lo = y.iter().cloned().fold(from.min(to), f64::min);
        let hi = y.iter().cloned().fold(from.max(to), f64::max);
        let pad = 0.1 * (hi - lo);
        let mut b = ChartBuilder::on(area);
        b.margin(10).x_label_area_size(30).y_label_area_size(50);
        if font {
            b.caption(title, ("sans-serif", 16));
        }
        let mut chart = b.build_cartesian_2d(
            -1.0..run.t.last().copied().unwrap_or(1.0),
            (lo - pad)..(hi + pad),
        )?;
        let mut mesh = chart.configure_mesh();
        if font {
            mesh.x_desc("t since step [s]");
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw()?;
        chart.draw_series(LineSeries::new(
            run.t.iter().map(|t| (*t, if *t < 0.0 { from } else { to })),
            BLACK.mix(0.5),
        ))?;
        chart.draw_series(LineSeries::new(
            run.t.iter().copied().zip(y.iter().copied()),
            BLUE.stroke_width(2),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Registers DejaVu Sans for plot text when the system has it; plots lose their labels otherwise.
fn register_font() -> bool {
    for path in [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ] {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}
