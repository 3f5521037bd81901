//! Flies an open-loop manoeuvre with the Hummingbird preset and writes the trajectory.
//!
//! ```text
//! cargo run --release -p quad-dynamics --example fly [-- OUT_DIR]
//! ```
//!
//! From hover at 2 m: a short differential-thrust pulse pitches the nose down, the opposite
//! pulse levels it, so the vehicle drifts forward; then a yaw pulse turns it and a brief
//! collective increase climbs. Writes `OUT_DIR/fly.csv` (default `out/`) and `fly.png`.

use std::io::Write;

use plotters::prelude::*;
use quad_dynamics::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let params = QuadParams::hummingbird();
    let mut quad = Quadrotor::hovering(params.clone(), Vec3::new(0.0, 0.0, 2.0))?;
    let w0 = params.hover_rotor_speed();
    let dt = 0.01;
    // (start, end, multipliers of the hover speed for rotors 1..4)
    let phases: [(f64, f64, [f64; 4]); 5] = [
        (1.0, 1.15, [0.97, 0.97, 1.03, 1.03]), // rear rotors up: nose down
        (1.15, 1.3, [1.03, 1.03, 0.97, 0.97]), // level out
        (3.0, 3.5, [1.04, 0.96, 1.04, 0.96]),  // rotors 1,3 (dir +1) faster: yaw left
        (3.5, 4.0, [0.96, 1.04, 0.96, 1.04]),  // stop the yaw
        (5.0, 5.5, [1.05, 1.05, 1.05, 1.05]),  // climb
    ];
    let mut csv = std::io::BufWriter::new(std::fs::File::create(out.join("fly.csv"))?);
    writeln!(csv, "t,x,y,z,vx,vy,vz,roll,pitch,yaw,w1,w2,w3,w4")?;
    let mut rows = Vec::new();
    let mut t = 0.0;
    while t < 7.0 {
        let m = phases
            .iter()
            .find(|(a, b, _)| t >= *a && t < *b)
            .map_or([1.0; 4], |p| p.2);
        let cmd = MotorCommand::new(m.map(|k| k * w0));
        quad.step(&cmd, dt)?;
        t += dt;
        let s = quad.state();
        let (roll, pitch, yaw) = s.attitude.euler_angles();
        let p = s.position;
        let v = s.velocity;
        let r = s.rotor_speeds;
        writeln!(
            csv,
            "{t:.3},{},{},{},{},{},{},{roll},{pitch},{yaw},{},{},{},{}",
            p.x, p.y, p.z, v.x, v.y, v.z, r[0], r[1], r[2], r[3]
        )?;
        rows.push((t, p, roll, pitch, yaw));
    }
    csv.flush()?;
    plot(&out.join("fly.png"), &rows)?;
    let s = quad.state();
    println!(
        "wrote {} and {}",
        out.join("fly.csv").display(),
        out.join("fly.png").display()
    );
    println!(
        "final position=({:.3}, {:.3}, {:.3}) m crashed={}",
        s.position.x,
        s.position.y,
        s.position.z,
        quad.crashed()
    );
    Ok(())
}

type Row = (f64, Vec3, f64, f64, f64);
/// A named curve of a panel: label, value of a row, colour.
type Series<'a> = (&'a str, Box<dyn Fn(&Row) -> f64>, RGBColor);

fn plot(path: &std::path::Path, rows: &[Row]) -> Result<(), Box<dyn std::error::Error>> {
    let font = load_font();
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(350);
    let t_end = rows.last().map_or(1.0, |r| r.0);
    let series: [Series<'_>; 3] = [
        ("x [m]", Box::new(|r: &Row| r.1.x), RED),
        ("y [m]", Box::new(|r: &Row| r.1.y), BLUE),
        ("z [m]", Box::new(|r: &Row| r.1.z), GREEN),
    ];
    draw_panel(&top, "position", font, t_end, rows, &series)?;
    let series: [Series<'_>; 3] = [
        ("roll [rad]", Box::new(|r: &Row| r.2), RED),
        ("pitch [rad]", Box::new(|r: &Row| r.3), BLUE),
        ("yaw [rad]", Box::new(|r: &Row| r.4), GREEN),
    ];
    draw_panel(&bottom, "attitude", font, t_end, rows, &series)?;
    root.present()?;
    Ok(())
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    font: bool,
    t_end: f64,
    rows: &[Row],
    series: &[Series<'_>],
) -> Result<(), Box<dyn std::error::Error>> {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (_, f, _) in series {
        for r in rows {
            lo = lo.min(f(r));
            hi = hi.max(f(r));
        }
    }
    let pad = 0.05 * (hi - lo).max(1e-3);
    let mut b = ChartBuilder::on(area);
    b.margin(10).x_label_area_size(30).y_label_area_size(50);
    if font {
        b.caption(title, ("sans-serif", 18));
    }
    let mut chart = b.build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
    let mut mesh = chart.configure_mesh();
    if !font {
        mesh.disable_x_mesh()
            .disable_y_mesh()
            .x_labels(0)
            .y_labels(0);
    } else {
        mesh.x_desc("t [s]");
    }
    mesh.draw()?;
    for (name, f, color) in series {
        let s = chart.draw_series(LineSeries::new(rows.iter().map(|r| (r.0, f(r))), color))?;
        if font {
            s.label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    if font {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// Registers DejaVu Sans for plot text when the system has it; plots lose their labels otherwise.
fn load_font() -> bool {
    const CANDIDATES: [&str; 2] = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ];
    for path in CANDIDATES {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}
