//! ROS 2 input and output through [`ros2_client`] (Atostek's pure-Rust client on RustDDS):
//! the node subscribes to a `sensor_msgs/msg/Image` topic and publishes
//! `geometry_msgs/msg/Twist`, with no ROS installation needed to build, test or run it.
//!
//! `ros2-client` was chosen over `r2r` and `rclrs` because both of those link the ROS 2 C
//! libraries (`rcl`) and so need a sourced ROS installation to build; `ros2-client` speaks
//! DDS/RTPS itself and interoperates with the DDS implementations ROS 2 ships (Cyclone DDS
//! and Fast DDS) on the wire.
//!
//! Topics and types follow ROS 2's mapping to DDS: topic `/camera/image_raw` is the DDS
//! topic `rt/camera/image_raw` of type `sensor_msgs::msg::dds_::Image_`, serialised as
//! CDR in the fields' declaration order.

use std::time::Duration;

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::image::ImageRef;
use crate::limits::Command;

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// Seconds as one number.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Capture time.
    pub stamp: Time,
    /// The camera's frame.
    pub frame_id: String,
}

/// `sensor_msgs/msg/Image`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageMsg {
    /// Stamp and frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`rgb8`, `bgr8`, ...).
    pub encoding: String,
    /// Whether multi-byte values are big-endian (irrelevant for 8-bit encodings).
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// The pixels.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

impl ros2_client::Message for ImageMsg {}

impl ImageMsg {
    /// The image as the node reads it: a typed error for an encoding not read.
    pub fn view(&self) -> Result<ImageRef<'_>> {
        let image = ImageRef {
            width: self.width,
            height: self.height,
            step: self.step,
            encoding: self.encoding.parse()?,
            data: &self.data,
        };
        image.validate()?;
        Ok(image)
    }
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Twist`, in the body frame (REP 103: x forward, z up).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// `linear.x`: forward speed, m/s; `y` and `z` zero.
    pub linear: Vector3,
    /// `angular.z`: yaw rate, rad/s, counter-clockwise seen from above; `x`, `y` zero.
    pub angular: Vector3,
}

impl ros2_client::Message for Twist {}

impl From<Command> for Twist {
    fn from(c: Command) -> Self {
        Self {
            linear: Vector3 {
                x: c.forward,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: c.yaw_rate,
                ..Vector3::default()
            },
        }
    }
}

/// The node's topics.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Config {
    /// The DDS domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// The node's name.
    pub node_name: String,
    /// The camera topic read (best-effort, keep last 1: the sensor-data profile, which
    /// matches reliable and best-effort publishers alike).
    pub image_topic: String,
    /// The command topic written (reliable, keep last 10).
    pub cmd_topic: String,
}

impl Default for Ros2Config {
    fn default() -> Self {
        Self {
            domain_id: 0,
            node_name: "tracking_node".into(),
            image_topic: "/camera/image_raw".into(),
            cmd_topic: "/cmd_vel".into(),
        }
    }
}

fn ros_err(what: &str, e: impl std::fmt::Debug) -> Error {
    Error::Ros2(format!("{what}: {e:?}"))
}

/// The node's ROS 2 endpoints: an image subscription and a Twist publisher.
pub struct Ros2Io {
    // Kept alive: dropping the node ends its endpoints.
    _node: Node,
    images: Subscription<ImageMsg>,
    twist: Publisher<Twist>,
    poll: Poll,
    events: Events,
}

impl std::fmt::Debug for Ros2Io {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Io").finish_non_exhaustive()
    }
}

impl Ros2Io {
    /// Joins the domain and creates the two endpoints.
    pub fn open(config: &Ros2Config) -> Result<Self> {
        let ctx = Context::with_options(
            ros2_client::dds::ContextOptions::new().domain_id(config.domain_id),
        )
        .map_err(|e| ros_err("creating the DDS participant", e))?;
        let mut node = ctx
            .new_node(
                NodeName::new("/", &config.node_name).map_err(|e| ros_err("node name", e))?,
                NodeOptions::new().enable_rosout(false),
            )
            .map_err(|e| ros_err("creating the node", e))?;
        let sensor_qos = QosProfile::subscription_default()
            .reliability_best_effort()
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 1 });
        let cmd_qos = QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 });
        let name = |t: &str| Name::parse(t).map_err(|e| ros_err(&format!("topic `{t}`"), e));
        let image_topic = node
            .create_topic(
                &name(&config.image_topic)?,
                MessageTypeName::new("sensor_msgs", "Image"),
                &sensor_qos,
            )
            .map_err(|e| ros_err("image topic", e))?;
        let cmd_topic = node
            .create_topic(
                &name(&config.cmd_topic)?,
                MessageTypeName::new("geometry_msgs", "Twist"),
                &cmd_qos,
            )
            .map_err(|e| ros_err("command topic", e))?;
        let mut images = node
            .create_subscription::<ImageMsg>(&image_topic, None)
            .map_err(|e| ros_err("image subscription", e))?;
        let twist = node
            .create_publisher::<Twist>(&cmd_topic, None)
            .map_err(|e| ros_err("command publisher", e))?;
        let poll = Poll::new().map_err(|e| Error::io("creating a poll", e))?;
        poll.registry()
            .register(&mut images, Token(0), Interest::READABLE)
            .map_err(|e| Error::io("registering the image subscription", e))?;
        Ok(Self {
            _node: node,
            images,
            twist,
            poll,
            events: Events::with_capacity(8),
        })
    }

    /// The next image, waiting at most `timeout` for one (`Ok(None)` if none came). A
    /// sample that cannot be deserialised is an error; the subscription goes on.
    pub fn next_image(&mut self, timeout: Duration) -> Result<Option<ImageMsg>> {
        if let Some((m, _)) = self
            .images
            .take()
            .map_err(|e| ros_err("reading an image", e))?
        {
            return Ok(Some(m));
        }
        self.poll
            .poll(&mut self.events, Some(timeout))
            .map_err(|e| Error::io("waiting for an image", e))?;
        Ok(self
            .images
            .take()
            .map_err(|e| ros_err("reading an image", e))?
            .map(|(m, _)| m))
    }

    /// Publishes `command` as a Twist.
    pub fn publish(&self, command: Command) -> Result<()> {
        self.twist
            .publish(Twist::from(command))
            .map_err(|e| ros_err("publishing a Twist", e))
    }
}
