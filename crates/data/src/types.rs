//! The recording model: metadata and the records of each stream.

use crate::camera::Camera;
use crate::rle::RleJson;
use serde::{Deserialize, Serialize};

/// Format identifier written in every `meta.json`.
pub const FORMAT_NAME: &str = "gazenav-recording";
/// Current format version.
pub const FORMAT_VERSION: u32 = 1;

/// The navigation scenario of a recording (GazeNav's three, plus anything else).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Walking behind a pedestrian.
    Following,
    /// Passing a slower pedestrian.
    Overtaking,
    /// Crossing a perpendicular flow.
    Crossing,
    /// Anything else (e.g. an imported recording without a label).
    Other,
}

impl Scenario {
    /// The three GazeNav scenarios, in the paper's order.
    pub const GAZENAV: [Scenario; 3] = [
        Scenario::Following,
        Scenario::Overtaking,
        Scenario::Crossing,
    ];

    /// Lower-case name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Following => "following",
            Scenario::Overtaking => "overtaking",
            Scenario::Crossing => "crossing",
            Scenario::Other => "other",
        }
    }
}

impl std::str::FromStr for Scenario {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "following" => Ok(Scenario::Following),
            "overtaking" => Ok(Scenario::Overtaking),
            "crossing" => Ok(Scenario::Crossing),
            "other" => Ok(Scenario::Other),
            _ => Err(crate::error::UnknownName::new(
                "scenario",
                s,
                "following, overtaking, crossing, other",
            )),
        }
    }
}

/// Where the scene frames are stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum VideoRef {
    /// An MP4 (H.264) file in the recording folder.
    Mp4 {
        /// File name relative to the recording folder.
        file: String,
    },
    /// An image sequence `DIR/000000.EXT`, numbered by frame index.
    Images {
        /// Folder relative to the recording folder.
        dir: String,
        /// Image extension (`png`).
        ext: String,
    },
}

/// `meta.json`: everything about a recording that is not a stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub format_version: u32,
    /// Recording id (= folder name).
    pub id: String,
    /// Wearer or simulated participant.
    pub participant: String,
    /// Place of the recording.
    pub scene: String,
    /// Navigation scenario.
    pub scenario: Scenario,
    /// Scene camera.
    pub camera: Camera,
    /// Start of the recording on the source clock, ns.
    pub time_origin_ns: i64,
    /// Scene frames, if stored.
    pub video: Option<VideoRef>,
    /// Provenance: importer or simulator, with its settings.
    pub source: serde_json::Value,
    /// What the importer noticed.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Frames that have a timestamp but no image, as inclusive `[first, last]` index ranges
    /// (e.g. a Neon part whose scene video is missing). Absent in `meta.json` when empty, so
    /// recordings written before the field existed read as "every frame has its image".
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub imageless_frames: Vec<[u32; 2]>,
}

impl Meta {
    /// A new metadata record with the format fields filled in.
    pub fn new(
        id: impl Into<String>,
        scenario: Scenario,
        camera: Camera,
        time_origin_ns: i64,
    ) -> Self {
        Meta {
            format: FORMAT_NAME.into(),
            format_version: FORMAT_VERSION,
            id: id.into(),
            participant: String::new(),
            scene: String::new(),
            scenario,
            camera,
            time_origin_ns,
            video: None,
            source: serde_json::Value::Null,
            warnings: vec![],
            imageless_frames: vec![],
        }
    }

    /// Whether frame `index` is marked as having no image ([`Meta::imageless_frames`]).
    pub fn is_imageless(&self, index: u32) -> bool {
        self.imageless_frames
            .iter()
            .any(|&[a, b]| a <= index && index <= b)
    }

    /// Number of frames marked as having no image.
    pub fn imageless_count(&self) -> usize {
        self.imageless_frames
            .iter()
            .filter(|[a, b]| a <= b)
            .map(|&[a, b]| (b - a) as usize + 1)
            .sum()
    }
}

/// One scene frame's timestamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameStamp {
    /// 0-based position in the video / image sequence.
    pub index: u32,
    /// Timestamp, ns.
    pub t_ns: i64,
}

/// One gaze sample in scene-camera pixels (distorted image, origin top-left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeSample {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Gaze point, or None for a missing sample.
    pub point: Option<(f64, f64)>,
    /// Whether the glasses were worn.
    pub worn: bool,
    /// Fixation this sample belongs to.
    pub fixation_id: Option<u32>,
    /// Saccade this sample belongs to.
    pub saccade_id: Option<u32>,
    /// Blink this sample belongs to.
    pub blink_id: Option<u32>,
}

impl GazeSample {
    /// A sample that can be used as a gaze point: present, worn, not in a blink.
    pub fn valid_point(&self) -> Option<(f64, f64)> {
        if self.worn && self.blink_id.is_none() {
            self.point
        } else {
            None
        }
    }
}

/// The walker on the ground plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// World x, metres.
    pub x_m: f64,
    /// World y, metres.
    pub y_m: f64,
}

/// Kinds of eye events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// Stabilised gaze.
    Fixation,
    /// Rapid shift between fixations.
    Saccade,
    /// Eyelid closure.
    Blink,
    /// Smooth pursuit: the eye follows a moving target (slow, sustained movement).
    Pursuit,
    /// Post-saccadic oscillation: the wobble of the eye right after a saccade.
    Pso,
}

impl EventKind {
    /// Name as written in `events.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Fixation => "fixation",
            EventKind::Saccade => "saccade",
            EventKind::Blink => "blink",
            EventKind::Pursuit => "pursuit",
            EventKind::Pso => "pso",
        }
    }
}

/// A fixation, saccade, blink, pursuit or PSO interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeEvent {
    /// Kind of event.
    pub kind: EventKind,
    /// Id, counting from 1 within the kind.
    pub id: u32,
    /// Start, ns.
    pub start_ns: i64,
    /// End, ns.
    pub end_ns: i64,
    /// Mean gaze point (fixations only).
    pub point: Option<(f64, f64)>,
}

/// One pedestrian instance in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    /// Persistent track id, or None for an untracked detection.
    pub track_id: Option<u32>,
    /// COCO box `[x, y, w, h]`, pixels.
    pub bbox: [f64; 4],
    /// Instance mask, COCO RLE.
    pub mask: RleJson,
    /// Ground-plane position, world metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<[f64; 2]>,
    /// Ground-plane velocity, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
}

/// The instances of one frame (one line of `instances.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameInstances {
    /// Frame index.
    pub frame: u32,
    /// Frame timestamp, ns.
    pub t_ns: i64,
    /// Pedestrians visible in the frame.
    pub instances: Vec<Instance>,
}

/// Ground truth of one simulated agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Agent id (= track id of its instances).
    pub id: u32,
    /// World position, metres.
    pub pos: [f64; 2],
    /// World velocity, m/s.
    pub vel: [f64; 2],
}

/// All agents at one frame (one line of `agents.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameAgents {
    /// Frame index.
    pub frame: u32,
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Every agent in the world.
    pub agents: Vec<AgentState>,
}

/// One IMU sample (Neon units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Timestamp, ns.
    pub t_ns: i64,
    /// Angular rate, deg/s.
    pub gyro_dps: [f32; 3],
    /// Acceleration, g.
    pub acc_g: [f32; 3],
    /// Orientation quaternion w, x, y, z.
    pub quat_wxyz: [f32; 4],
}
