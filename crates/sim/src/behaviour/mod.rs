//! Scripted ego-walker behaviours for the three GazeNav scenarios. Each is a
//! [`Controller`](crate::ego::Controller) whose decisions use only what the gaze has taken in
//! ([`percept`]) and which tells the gaze model which pedestrians those decisions depend on.

pub mod crossing;
pub mod following;
pub mod overtaking;
pub mod percept;
pub mod steer;

pub use crossing::Crossing;
pub use following::Following;
pub use overtaking::Overtaking;
