//! Sparse optical flow for ego-motion removal (Lee 2022, method (a)).
//!
//! - [`image`]: float images, bilinear sampling, OpenCV's `pyrDown` pyramid;
//! - [`corners`]: Shi–Tomasi minimum-eigenvalue corner response (OpenCV `cornerMinEigenVal`);
//! - [`lk`]: pyramidal Lucas–Kanade (Bouguet 2001, as OpenCV `calcOpticalFlowPyrLK`);
//! - [`grid`]: Lee's (2022) M×N grid of one corner per cell, neighbour median test, box masking
//!   and interpolation of empty cells.
//!
//! Why not `kornia-imgproc` 0.2: its pyramidal LK only accepts a 21×21 window
//! (`PyrLKParams::win_size`, "only a window size of exactly 21 is supported"), which at the
//! simulator's 160×120 frames covers an eighth of the image width and most of the coarsest
//! pyramid level; it works on its own `Image<f32, C>` tensor type (kornia-image,
//! kornia-tensor, kornia-algebra, `wide` SIMD and rayon, none of them built in this workspace),
//! and it parallelises over points with rayon. The algorithms are small, so they are written
//! here on `image::GrayImage`, single-threaded and deterministic, with OpenCV's defaults.

pub mod corners;
pub mod grid;
pub mod image;
pub mod lk;

pub use grid::{GridConfig, GridFlow};
pub use lk::{LkConfig, LkResult};
