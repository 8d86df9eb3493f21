//! `sarcoach-msgs`: the messages of the sarcoach node graph as plain serde structs, fields in
//! the order of their ROS 2 Jazzy definitions, so that CDR (de)serialisation by ros2-client gives
//! the bytes any ROS 2 node expects. Standard types where ROS 2 has one; `sarcoach_msgs/Advice`
//! and `sarcoach_msgs/MissionState` are defined by the interface package in
//! `msgs/sarcoach_msgs/msg/`, whose text is embedded here and checked against the structs by a test.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// A ROS 2 message type.
pub trait Message: Serialize + for<'de> Deserialize<'de> + Default {
    /// Package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// Type name, e.g. `LaserScan`.
    const NAME: &'static str;
    /// The `.msg` definition.
    const DEFINITION: &'static str;
    /// Every message type the definition uses, directly or through another, as `pkg/Name`.
    const DEPENDENCIES: &'static [&'static str];

    /// `pkg/msg/Name`, as rosbag2 and `ros2 topic` spell it.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// `pkg::msg::dds_::Name_`, the DDS type name.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

macro_rules! message {
    ($t:ty, $pkg:literal, $name:literal, [$($dep:literal),*], $def:expr) => {
        impl Message for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const DEFINITION: &'static str = $def;
            const DEPENDENCIES: &'static [&'static str] = &[$($dep),*];
        }
    };
}

/// builtin_interfaces/Time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds in [0, 1e9).
    pub nanosec: u32,
}

impl Time {
    /// `seconds` as a Time (negative values clamp to 0).
    pub fn from_secs_f64(seconds: f64) -> Self {
        let s = seconds.max(0.0);
        let sec = s.floor();
        Time {
            sec: sec as i32,
            nanosec: (((s - sec) * 1e9).round() as u32).min(999_999_999),
        }
    }

    /// Seconds as f64.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}
message!(
    Time,
    "builtin_interfaces",
    "Time",
    [],
    "int32 sec\nuint32 nanosec\n"
);

/// std_msgs/Header.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp (simulation time in the sarcoach graph).
    pub stamp: Time,
    /// Frame of the data.
    pub frame_id: String,
}
message!(
    Header,
    "std_msgs",
    "Header",
    ["builtin_interfaces/Time"],
    "builtin_interfaces/Time stamp\nstring frame_id\n"
);

/// geometry_msgs/Point.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}
message!(
    Point,
    "geometry_msgs",
    "Point",
    [],
    "float64 x\nfloat64 y\nfloat64 z\n"
);

/// geometry_msgs/Quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// Rotation by `yaw` about z.
    pub fn from_yaw(yaw: f64) -> Self {
        let [x, y, z, w] = sarcoach_core::measure::wire::quaternion_from_yaw(yaw);
        Quaternion { x, y, z, w }
    }

    /// Yaw of this rotation (about z), taking the quaternion as given.
    pub fn yaw(&self) -> f64 {
        sarcoach_core::measure::wire::yaw_from_quaternion([self.x, self.y, self.z, self.w])
    }

    /// ‖q‖².
    pub fn norm_squared(&self) -> f64 {
        self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w
    }

    /// Yaw of this rotation as a receiver should read it: a quaternion whose ‖q‖² is within
    /// [`UNIT_QUATERNION_TOLERANCE`] of 1 is normalised first (one off by float rounding only, as
    /// [`Quaternion::from_yaw`] makes, is read as given); any other — zero, scaled, not finite —
    /// is no rotation and gives `None`.
    pub fn unit_yaw(&self) -> Option<f64> {
        let n2 = self.norm_squared();
        if !n2.is_finite() || (n2 - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return None;
        }
        if (n2 - 1.0).abs() <= 4.0 * f64::EPSILON {
            return Some(self.yaw());
        }
        let n = n2.sqrt();
        Some(
            Quaternion {
                x: self.x / n,
                y: self.y / n,
                z: self.z / n,
                w: self.w / n,
            }
            .yaw(),
        )
    }
}

/// How far ‖q‖² may be from 1 for a received quaternion to be taken (normalised) as a rotation:
/// the tolerance tf2 applies to the transforms it is given.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-2;
message!(
    Quaternion,
    "geometry_msgs",
    "Quaternion",
    [],
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
);

/// geometry_msgs/Pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}
message!(
    Pose,
    "geometry_msgs",
    "Pose",
    ["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    "Point position\nQuaternion orientation\n"
);

/// geometry_msgs/PoseWithCovariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Row-major 6×6 covariance (x, y, z, roll, pitch, yaw).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}
message!(
    PoseWithCovariance,
    "geometry_msgs",
    "PoseWithCovariance",
    [
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion"
    ],
    "Pose pose\nfloat64[36] covariance\n"
);

/// geometry_msgs/Vector3.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
message!(
    Vector3,
    "geometry_msgs",
    "Vector3",
    [],
    "float64 x\nfloat64 y\nfloat64 z\n"
);

/// geometry_msgs/Twist.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}
message!(
    Twist,
    "geometry_msgs",
    "Twist",
    ["geometry_msgs/Vector3"],
    "Vector3 linear\nVector3 angular\n"
);

/// geometry_msgs/TwistWithCovariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// Twist.
    pub twist: Twist,
    /// Row-major 6×6 covariance.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}
message!(
    TwistWithCovariance,
    "geometry_msgs",
    "TwistWithCovariance",
    ["geometry_msgs/Twist", "geometry_msgs/Vector3"],
    "Twist twist\nfloat64[36] covariance\n"
);

/// geometry_msgs/TwistStamped: the velocity command (`cmd_vel`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Header; `frame_id` `map` (world-frame velocity) or `base_link` (forward speed + yaw rate).
    pub header: Header,
    /// The command.
    pub twist: Twist,
}
message!(
    TwistStamped,
    "geometry_msgs",
    "TwistStamped",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3"
    ],
    "std_msgs/Header header\nTwist twist\n"
);

/// geometry_msgs/PointStamped (the moving target).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointStamped {
    /// Header.
    pub header: Header,
    /// The point.
    pub point: Point,
}
message!(
    PointStamped,
    "geometry_msgs",
    "PointStamped",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Point"
    ],
    "std_msgs/Header header\nPoint point\n"
);

/// sensor_msgs/LaserScan.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LaserScan {
    /// Header (frame `base_link`).
    pub header: Header,
    /// Bearing of the first ray, rad.
    pub angle_min: f32,
    /// Bearing of the last ray, rad.
    pub angle_max: f32,
    /// Angle between rays, rad.
    pub angle_increment: f32,
    /// Time between measurements, s.
    pub time_increment: f32,
    /// Time between scans, s.
    pub scan_time: f32,
    /// Minimum range, m.
    pub range_min: f32,
    /// Maximum range, m.
    pub range_max: f32,
    /// Ranges, m.
    pub ranges: Vec<f32>,
    /// Intensities (empty).
    pub intensities: Vec<f32>,
}
message!(
    LaserScan,
    "sensor_msgs",
    "LaserScan",
    ["std_msgs/Header", "builtin_interfaces/Time"],
    "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n"
);

/// sensor_msgs/BatteryState (Jazzy).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BatteryState {
    /// Header.
    pub header: Header,
    /// Voltage, V (NaN: unknown).
    pub voltage: f32,
    /// Temperature, °C (NaN: unknown).
    pub temperature: f32,
    /// Current, A (NaN: unknown).
    pub current: f32,
    /// Charge, Ah (NaN: unknown).
    pub charge: f32,
    /// Capacity, Ah (NaN: unknown).
    pub capacity: f32,
    /// Design capacity, Ah (NaN: unknown).
    pub design_capacity: f32,
    /// State of charge in [0, 1]: the paper's b.
    pub percentage: f32,
    /// POWER_SUPPLY_STATUS_*.
    pub power_supply_status: u8,
    /// POWER_SUPPLY_HEALTH_*.
    pub power_supply_health: u8,
    /// POWER_SUPPLY_TECHNOLOGY_*.
    pub power_supply_technology: u8,
    /// Battery present.
    pub present: bool,
    /// Cell voltages.
    pub cell_voltage: Vec<f32>,
    /// Cell temperatures.
    pub cell_temperature: Vec<f32>,
    /// Location.
    pub location: String,
    /// Serial number.
    pub serial_number: String,
}
message!(
    BatteryState,
    "sensor_msgs",
    "BatteryState",
    ["std_msgs/Header", "builtin_interfaces/Time"],
    "uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0\nuint8 POWER_SUPPLY_STATUS_CHARGING = 1\nuint8 POWER_SUPPLY_STATUS_DISCHARGING = 2\nuint8 POWER_SUPPLY_STATUS_NOT_CHARGING = 3\nuint8 POWER_SUPPLY_STATUS_FULL = 4\nuint8 POWER_SUPPLY_HEALTH_UNKNOWN = 0\nuint8 POWER_SUPPLY_HEALTH_GOOD = 1\nuint8 POWER_SUPPLY_TECHNOLOGY_UNKNOWN = 0\nstd_msgs/Header header\nfloat32 voltage\nfloat32 temperature\nfloat32 current\nfloat32 charge\nfloat32 capacity\nfloat32 design_capacity\nfloat32 percentage\nuint8 power_supply_status\nuint8 power_supply_health\nuint8 power_supply_technology\nbool present\nfloat32[] cell_voltage\nfloat32[] cell_temperature\nstring location\nstring serial_number\n"
);

/// nav_msgs/Odometry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Header (frame `odom`).
    pub header: Header,
    /// Child frame (`base_link`).
    pub child_frame_id: String,
    /// Pose in `odom`.
    pub pose: PoseWithCovariance,
    /// Velocity in `base_link`.
    pub twist: TwistWithCovariance,
}
message!(
    Odometry,
    "nav_msgs",
    "Odometry",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3"
    ],
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"
);

/// nav_msgs/MapMetaData.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Cell size, m.
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Pose of cell (0, 0)'s corner in the map frame.
    pub origin: Pose,
}
message!(
    MapMetaData,
    "nav_msgs",
    "MapMetaData",
    [
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion"
    ],
    "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"
);

/// nav_msgs/OccupancyGrid.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Header (frame `map`).
    pub header: Header,
    /// Geometry.
    pub info: MapMetaData,
    /// Row-major cells, 0 free, 100 occupied, −1 unknown.
    pub data: Vec<i8>,
}
message!(
    OccupancyGrid,
    "nav_msgs",
    "OccupancyGrid",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "nav_msgs/MapMetaData",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion"
    ],
    "std_msgs/Header header\nMapMetaData info\nint8[] data\n"
);

/// sarcoach_msgs/Advice (`msgs/sarcoach_msgs/msg/Advice.msg`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Advice {
    /// Header (frame `map`).
    pub header: Header,
    /// Step the advice is for.
    pub step: u32,
    /// [`Advice::EMERGENCY`], [`Advice::AVOIDANCE`] or [`Advice::NOMINAL`].
    pub regime: u8,
    /// d_min, m.
    pub d_min: f64,
    /// ψ_adv, rad.
    pub advised_heading: f64,
    /// Speed cap, m/s.
    pub speed_cap: f64,
    /// Sector half-width, rad.
    pub sector_half_width: f64,
    /// Active goal.
    pub active_goal: Point,
    /// Recommended discrete action ids.
    pub recommended: Vec<u8>,
    /// Avoided discrete action ids.
    pub avoided: Vec<u8>,
    /// ω_avoid.
    pub w_avoid: f64,
    /// ω_rec.
    pub w_rec: f64,
    /// ω_exp.
    pub w_exp: f64,
    /// Bearing of the nearest return, rad.
    pub nearest_bearing: f64,
    /// Goal bearing ψ_g, rad.
    pub goal_bearing: f64,
    /// Goal distance, m.
    pub goal_distance: f64,
    /// ψ_free, rad.
    pub free_heading: f64,
    /// ψ_rep, rad.
    pub repulsive_heading: f64,
    /// The cap as the discrete action set applies it: max(speed_cap, the slowest moving level), m/s (design A5).
    pub discrete_speed_cap: f64,
    /// Delivery goal index; −1: terminal; −2: moving target.
    pub active_goal_index: i32,
    /// Stuck-detector switch active.
    pub goal_switched: bool,
    /// r_stop of the avoided-set test, m.
    pub r_stop: f64,
    /// Half-width of the rays judged together for one direction, rad.
    pub clearance_window_half_width: f64,
    /// Radius of the swept disk (airframe + contact margin), m.
    pub swept_radius: f64,
    /// MA-ER's risk argument ∈ [0, 1].
    pub risk: f64,
}

impl Advice {
    /// Regime constant.
    pub const EMERGENCY: u8 = 0;
    /// Regime constant.
    pub const AVOIDANCE: u8 = 1;
    /// Regime constant.
    pub const NOMINAL: u8 = 2;
}
message!(
    Advice,
    "sarcoach_msgs",
    "Advice",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Point"
    ],
    include_str!("../sarcoach_msgs/msg/Advice.msg")
);

/// sarcoach_msgs/MissionState (`msgs/sarcoach_msgs/msg/MissionState.msg`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MissionState {
    /// Header (frame `map`).
    pub header: Header,
    /// Episode number.
    pub episode: u32,
    /// Step.
    pub step: u32,
    /// Delivery goals.
    pub goals: Vec<Point>,
    /// Visited flags.
    pub visited: Vec<bool>,
    /// Terminal destination.
    pub terminal: Point,
    /// Whether `target` is meaningful.
    pub has_target: bool,
    /// Moving target.
    pub target: Point,
    /// Outcome constant.
    pub outcome: u8,
    /// Return so far.
    pub episode_return: f64,
    /// r_t of the step that led here (0 at step 0).
    pub reward: f64,
    /// That step ended the episode in a true terminal state.
    pub terminated: bool,
    /// That step ended the episode by the horizon.
    pub truncated: bool,
    /// No valid command was executed to get here (hold).
    pub held: bool,
    /// Stamp of the executed command.
    pub executed_stamp: Time,
    /// Twist of the executed command.
    pub executed: Twist,
}

impl MissionState {
    /// Outcome constant.
    pub const RUNNING: u8 = 0;
    /// Outcome constant.
    pub const SUCCESS: u8 = 1;
    /// Outcome constant.
    pub const COLLISION: u8 = 2;
    /// Outcome constant.
    pub const BATTERY_DEPLETED: u8 = 3;
    /// Outcome constant.
    pub const TIMEOUT: u8 = 4;
}
message!(
    MissionState,
    "sarcoach_msgs",
    "MissionState",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Point",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3"
    ],
    include_str!("../sarcoach_msgs/msg/MissionState.msg")
);

/// geometry_msgs/Transform.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}
message!(
    Transform,
    "geometry_msgs",
    "Transform",
    ["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
    "Vector3 translation
Quaternion rotation
"
);

/// geometry_msgs/TransformStamped: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Header (parent frame).
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// The transform.
    pub transform: Transform,
}
message!(
    TransformStamped,
    "geometry_msgs",
    "TransformStamped",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion"
    ],
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
);

/// tf2_msgs/TFMessage (`tf`, `tf_static`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TFMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}
message!(
    TFMessage,
    "tf2_msgs",
    "TFMessage",
    [
        "geometry_msgs/TransformStamped",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion"
    ],
    "geometry_msgs/TransformStamped[] transforms\n"
);

/// builtin_interfaces/Duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds in [0, 1e9).
    pub nanosec: u32,
}
message!(
    Duration,
    "builtin_interfaces",
    "Duration",
    [],
    "int32 sec\nuint32 nanosec\n"
);

/// std_msgs/ColorRGBA: components in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}
message!(
    ColorRGBA,
    "std_msgs",
    "ColorRGBA",
    [],
    "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"
);

/// sensor_msgs/CompressedImage (a field of Marker; the graph sends it empty).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// `jpeg`, `png`, ….
    pub format: String,
    /// The image.
    pub data: Vec<u8>,
}
message!(
    CompressedImage,
    "sensor_msgs",
    "CompressedImage",
    ["std_msgs/Header", "builtin_interfaces/Time"],
    "std_msgs/Header header\nstring format\nuint8[] data\n"
);

/// visualization_msgs/UVCoordinate (a texture coordinate of Marker).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}
message!(
    UVCoordinate,
    "visualization_msgs",
    "UVCoordinate",
    [],
    "float32 u\nfloat32 v\n"
);

/// visualization_msgs/MeshFile (an embedded mesh of Marker; the graph sends it empty).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (its extension gives the format).
    pub filename: String,
    /// The file's bytes.
    pub data: Vec<u8>,
}
message!(
    MeshFile,
    "visualization_msgs",
    "MeshFile",
    [],
    "string filename\nuint8[] data\n"
);

/// visualization_msgs/Marker (ROS 2 Jazzy: with the texture and mesh-file fields).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    /// Frame and stamp.
    pub header: Header,
    /// Namespace; with `id`, what a later marker replaces.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape (`Marker::ARROW`, …).
    #[serde(rename = "type")]
    pub kind: i32,
    /// `Marker::ADD`, `DELETE`, `DELETEALL`.
    pub action: i32,
    /// Pose of the marker.
    pub pose: Pose,
    /// Size, m (per shape).
    pub scale: Vector3,
    /// Colour of the whole marker.
    pub color: ColorRGBA,
    /// How long the marker stays (0: until replaced or deleted).
    pub lifetime: Duration,
    /// Re-transform into the fixed frame every frame.
    pub frame_locked: bool,
    /// Points of list shapes.
    pub points: Vec<Point>,
    /// Per-point colours (empty: `color`).
    pub colors: Vec<ColorRGBA>,
    /// Texture URI.
    pub texture_resource: String,
    /// Embedded texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of TEXT_VIEW_FACING.
    pub text: String,
    /// Mesh URI.
    pub mesh_resource: String,
    /// Embedded mesh.
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// Arrow shape.
    pub const ARROW: i32 = 0;
    /// Cube shape.
    pub const CUBE: i32 = 1;
    /// Sphere shape.
    pub const SPHERE: i32 = 2;
    /// Cylinder shape.
    pub const CYLINDER: i32 = 3;
    /// Connected line through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// A line per pair of `points`.
    pub const LINE_LIST: i32 = 5;
    /// A sphere at each of `points`.
    pub const SPHERE_LIST: i32 = 7;
    /// Text facing the viewer.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// A triangle per three `points`.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Add or replace.
    pub const ADD: i32 = 0;
    /// Delete one marker.
    pub const DELETE: i32 = 2;
    /// Delete every marker (of the namespace, or all when it is empty).
    pub const DELETEALL: i32 = 3;
}
message!(
    Marker,
    "visualization_msgs",
    "Marker",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA",
        "builtin_interfaces/Duration",
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile"
    ],
    "int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
"
);

/// visualization_msgs/MarkerArray (`markers`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    /// Markers, applied in order.
    pub markers: Vec<Marker>,
}
message!(
    MarkerArray,
    "visualization_msgs",
    "MarkerArray",
    [
        "visualization_msgs/Marker",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA",
        "builtin_interfaces/Duration",
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile"
    ],
    "Marker[] markers\n"
);

/// The definition of `pkg/Name` among the types of this crate.
pub fn definition(type_name: &str) -> Option<&'static str> {
    macro_rules! find {
        ($($t:ty),*) => {
            $(if type_name == format!("{}/{}", <$t>::PACKAGE, <$t>::NAME) { return Some(<$t>::DEFINITION); })*
        };
    }
    find!(
        Time,
        Header,
        Point,
        Quaternion,
        Pose,
        PoseWithCovariance,
        Vector3,
        Twist,
        TwistWithCovariance,
        TwistStamped,
        PointStamped,
        LaserScan,
        BatteryState,
        Odometry,
        MapMetaData,
        OccupancyGrid,
        Advice,
        MissionState,
        Transform,
        TransformStamped,
        TFMessage,
        Duration,
        ColorRGBA,
        CompressedImage,
        UVCoordinate,
        MeshFile,
        Marker,
        MarkerArray
    );
    None
}

/// The rosbag2 `ros2msg` schema of `M`: its definition, then every dependency after a line of 80
/// `=` and `MSG: pkg/Name`.
pub fn bag_schema<M: Message>() -> String {
    let mut s = M::DEFINITION.to_string();
    for dep in M::DEPENDENCIES {
        s += &format!(
            "\n{}\nMSG: {dep}\n{}",
            "=".repeat(80),
            definition(dep).unwrap_or("")
        );
    }
    s
}
