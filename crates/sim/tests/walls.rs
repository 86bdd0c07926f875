//! The ego's wall repulsion: on by default (it steers any controller off the fronts), off with
//! `EgoParams.wall_weight = Some(0)`, where only the contact force keeps the ego out of a wall.

use gazenav_data::Scenario;
use gazenav_sim::ego::{Command, Controller, EgoParams, Observation};
use gazenav_sim::geom::V2;
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::{SimConfig, World};

struct Fixed(V2);

impl Controller for Fixed {
    fn command(&mut self, _obs: &Observation) -> Command {
        Command::Velocity(self.0)
    }
}

/// Walks 3 s commanded along `v` from 0.6 m off the left front; returns the ego's final y
/// and the front's y.
fn walk(wall_weight: Option<f64>, v: V2) -> (f64, f64) {
    let scene = Scene::street(10.0, 1);
    let mut cfg = SimConfig::new(
        Scenario::Following,
        scene,
        Participant::generate(0, 1),
        3.0,
        1,
    );
    cfg.crowd.density = 0.0;
    cfg.ego.social_weight = 0.0;
    cfg.ego.wall_weight = wall_weight;
    let hw = cfg.scene.half_width;
    let mut w = World::with_controller(cfg, Box::new(Fixed(v)));
    w.ego.pos = V2::new(0.0, hw - 0.6);
    w.ego.vel = v;
    w.ego.heading = v.angle();
    while w.tick() < 600 {
        w.step_gaze();
        w.advance();
    }
    (w.ego.pos.y, hw)
}

#[test]
fn wall_repulsion_is_on_by_default_and_off_at_weight_zero() {
    let along = V2::new(1.2, 0.0);
    let (y, hw) = walk(None, along);
    assert!(y < hw - 0.8, "pushed off the front: {y}");
    let (y, hw) = walk(Some(0.0), along);
    assert!((y - (hw - 0.6)).abs() < 1e-6, "walks on along it: {y}");
    // Into the front: the contact force still stops it.
    let (y, hw) = walk(Some(0.0), V2::new(1.0, 0.5));
    assert!(y < hw && y > hw - 0.25, "touching, not through: {y}");
}

#[test]
fn the_default_wall_weight_is_not_serialised() {
    let j = serde_json::to_value(EgoParams::default()).unwrap();
    assert!(j.get("wall_weight").is_none());
    let p: EgoParams = serde_json::from_value(j).unwrap();
    assert_eq!(p.wall_weight, None);
}
