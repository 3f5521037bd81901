//! [`NodeInSim`]: the node flying the simulator in closed loop. The environment's frames
//! reach the node as camera images would (optionally enlarged and in another channel
//! order, so that preprocessing runs), and its commands go back as the environment's
//! normalised actions; so every episode tool of `tracking-env` (`run_episode`, the
//! metrics) scores the node as it would fly.

use std::time::{Duration, Instant};

use tracking_env::{ControlInput, HighLevel, Scenario};

use crate::error::Result;
use crate::image::{Encoding, ImageRef};
use crate::node::{Decision, NodeConfig, TrackingNode};

/// How the simulator's frames are presented to the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Presentation {
    /// Each pixel becomes an `upscale x upscale` block (1: the frame as rendered).
    pub upscale: u32,
    /// The channel order sent.
    pub encoding: Encoding,
}

impl Default for Presentation {
    fn default() -> Self {
        Self {
            upscale: 1,
            encoding: Encoding::Rgb8,
        }
    }
}

/// Writes `rgb` (`w x h`, RGB) enlarged by `k` in `encoding` into `out`.
pub fn present(rgb: &[u8], w: usize, h: usize, p: Presentation, out: &mut Vec<u8>) {
    let k = p.upscale.max(1) as usize;
    let ch = p.encoding.channels();
    let [ro, go, bo] = p.encoding.rgb_offsets();
    out.clear();
    out.resize(w * k * h * k * ch, 255);
    let row = w * k * ch;
    for y in 0..h * k {
        for x in 0..w * k {
            let s = &rgb[((y / k) * w + x / k) * 3..][..3];
            let d = &mut out[y * row + x * ch..][..ch];
            d[ro] = s[0];
            d[go] = s[1];
            d[bo] = s[2];
        }
    }
}

/// The node as a [`HighLevel`] controller of the simulator, timing each frame's path
/// from arrival to command.
pub struct NodeInSim {
    node: TrackingNode,
    period: f64,
    presentation: Presentation,
    buf: Vec<u8>,
    /// Arrival-to-command time of every frame since the start.
    pub latencies: Vec<Duration>,
    /// Every decision since the start.
    pub decisions: Vec<Decision>,
    clock: f64,
}

impl std::fmt::Debug for NodeInSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeInSim")
            .field("node", &self.node)
            .field("presentation", &self.presentation)
            .finish_non_exhaustive()
    }
}

impl NodeInSim {
    /// The node of `config` on `scenario`'s control period.
    pub fn new(
        config: NodeConfig,
        scenario: &Scenario,
        presentation: Presentation,
    ) -> Result<Self> {
        Ok(Self {
            node: TrackingNode::new(config)?,
            period: scenario.control_period,
            presentation,
            buf: Vec::new(),
            latencies: Vec::new(),
            decisions: Vec::new(),
            clock: 0.0,
        })
    }

    /// The node.
    pub fn node(&self) -> &TrackingNode {
        &self.node
    }
}

impl HighLevel for NodeInSim {
    fn reset(&mut self, _input: &ControlInput<'_>) {
        self.node.reset();
        // A new episode is a new stream: its clock starts past the last one's, with a gap.
        self.clock += 10.0 * self.period + 1.0;
    }

    fn act(&mut self, input: &ControlInput<'_>) -> tracking_env::Result<Vec<f32>> {
        let s = &input.sensors;
        let f = s.frame();
        let (w, h) = (f.width as usize, f.height as usize);
        present(&f.rgb, w, h, self.presentation, &mut self.buf);
        let k = self.presentation.upscale.max(1);
        let image = ImageRef::packed(
            f.width * k,
            f.height * k,
            self.presentation.encoding,
            &self.buf,
        );
        let (roll, pitch, yaw) = s.attitude.euler_angles();
        self.node.set_attitude(roll, pitch, yaw);
        self.node.set_altitude(s.altitude);
        self.clock += self.period;
        let t0 = Instant::now();
        let d = self
            .node
            .on_frame(&image, self.clock, self.clock)
            .map_err(|e| tracking_env::Error::Config(format!("node: {e}")))?;
        self.latencies.push(t0.elapsed());
        let c = self.node.config();
        let action = vec![
            (d.command.forward / c.c_fb) as f32,
            (d.command.yaw_rate / c.c_yaw) as f32,
        ];
        self.decisions.push(d);
        Ok(action)
    }
}

/// The `q`-quantile (0..=1) of `d`, nearest rank; zero for none.
pub fn quantile(d: &[Duration], q: f64) -> Duration {
    if d.is_empty() {
        return Duration::ZERO;
    }
    let mut v = d.to_vec();
    v.sort();
    let i = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}
