//! The steering-only closed loop (gaze-modulated dropout, Table III) on known cases: the expert
//! keeps a quiet street, zero steering makes counted infractions, interventions land clear of
//! everyone, and the overtaking detector counts a scripted pass.

use gazenav_data::Scenario;
use gazenav_drive::steering::{
    clearance, intervention_spot, loop_config, run_closed_loop, AttemptOutcome, ExpertSteering,
    InfractionKind, LoopSpec, SteeredWorld, SteeringPolicy, ZeroSteering, CLEARANCE_M, DEBOUNCE_S,
};
use gazenav_sim::crowd::{Appearance, Pedestrian};
use gazenav_sim::geom::V2;
use rand::SeedableRng;

fn quiet_street(seconds: f64) -> LoopSpec {
    LoopSpec {
        start_yaw_deg: 0.0,
        ..LoopSpec::table3(false, seconds)
    }
}

fn walk(
    spec: &LoopSpec,
    seed: u64,
    yaw_deg: f64,
    p: &mut dyn SteeringPolicy,
) -> gazenav_drive::steering::LoopEpisode {
    let mut w = SteeredWorld::new(loop_config(spec, seed).unwrap());
    w.set_start_yaw(yaw_deg.to_radians());
    w.run(p, spec.seconds, spec.setting(), seed).unwrap()
}

#[test]
fn closed_loop_expert_keeps_a_quiet_street_zero_steering_makes_counted_infractions() {
    let spec = quiet_street(30.0);
    for yaw in [0.0, 12.0] {
        let e = walk(&spec, 0, yaw, &mut ExpertSteering);
        assert!(e.infractions.is_empty(), "yaw {yaw}: {:?}", e.infractions);
        assert!(e.distance_m > 30.0 * 1.2, "{} m", e.distance_m);
    }
    // From a start turned 12° towards the nearer building front, s ≡ 0 walks into the pavement
    // furniture or the front, is put back, and (heading along the route) then walks on.
    let z = walk(&spec, 0, 12.0, &mut ZeroSteering);
    assert!(!z.infractions.is_empty());
    for i in &z.infractions {
        assert!(matches!(
            i.kind,
            InfractionKind::Wall | InfractionKind::Obstacle
        ));
        assert!(i.reset_clearance_m >= CLEARANCE_M);
    }
    assert!(z.distance_per_infraction() < z.distance_m + 1e-9);
}

#[test]
fn zero_steering_in_crossing_makes_wall_infractions_that_are_counted_and_reset() {
    let spec = LoopSpec {
        scenario: Scenario::Crossing,
        ..quiet_street(30.0)
    };
    let z = walk(&spec, 2, 0.0, &mut ZeroSteering);
    assert!(z.infractions.len() >= 2, "{:?}", z.infractions);
    let cfg = loop_config(&spec, 2).unwrap();
    let hw = cfg.scene.half_width;
    for (k, i) in z.infractions.iter().enumerate() {
        assert_eq!(i.kind, InfractionKind::Wall);
        assert!(
            i.pos[1].abs() > hw - 0.25 - 0.05 - 0.1,
            "at a front: {:?}",
            i.pos
        );
        // Put back on the crossing line, clear of the front.
        assert!(i.reset_clearance_m >= CLEARANCE_M);
        assert!(hw - i.reset_to[1].abs() >= 0.25 + CLEARANCE_M - 1e-9);
        assert!(i.distance_m > 0.5, "one contact is one infraction");
        if k > 0 {
            assert!(i.t_s - z.infractions[k - 1].t_s >= DEBOUNCE_S);
        }
    }
    // The crossing line is walked wall to wall: alternate sides.
    assert!(z
        .infractions
        .windows(2)
        .all(|w| w[0].pos[1] * w[1].pos[1] < 0.0));
    // The expert turns round at the fronts.
    let e = walk(&spec, 2, 0.0, &mut ExpertSteering);
    assert!(e.infractions.is_empty(), "{:?}", e.infractions);
}

/// Always the same steering.
struct Constant(f64);

impl SteeringPolicy for Constant {
    fn name(&self) -> String {
        format!("constant-{}", self.0)
    }
    fn steer(&mut self, _input: &gazenav_drive::steering::SteerInput) -> Result<f64, String> {
        Ok(self.0)
    }
}

#[test]
fn walking_round_in_circles_leaves_the_walkway_direction() {
    // Full left steering turns the walker round; each time it faces backwards for over a
    // second (or meets a front) it is counted and put back heading along the street.
    let e = walk(&quiet_street(20.0), 1, 0.0, &mut Constant(1.0));
    let heading = e.count(InfractionKind::Heading);
    assert!(heading >= 2, "{:?}", e.infractions);
    for w in e.infractions.windows(2) {
        assert!(w[1].t_s - w[0].t_s >= DEBOUNCE_S);
    }
    // Steering outside [−1, 1] is clamped: the same walk.
    let f = walk(&quiet_street(20.0), 1, 0.0, &mut Constant(3.0));
    assert_eq!(f.infractions.len(), e.infractions.len());
    assert_eq!(f.distance_m, e.distance_m);
}

fn ped(id: u32, pos: V2, speed: f64, seed: u64) -> Pedestrian {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let look = Appearance::random(&mut rng);
    Pedestrian {
        id,
        pos,
        vel: V2::new(speed, 0.0),
        desired_speed: speed,
        dir: V2::new(1.0, 0.0),
        radius: 0.2 + 0.06 * look.shoulder / 0.46,
        look,
        flow: 0,
    }
}

#[test]
fn an_intervention_lands_clear_of_everyone() {
    let spec = LoopSpec::table3(true, 5.0);
    let mut w = SteeredWorld::new(loop_config(&spec, 3).unwrap());
    // Pedestrians every 0.5 m on the route around the ego: the spot must be searched for.
    let o = w.route.origin;
    for k in -6..=6 {
        let id = 10_000 + (k + 6) as u32;
        w.world.crowd.peds.push(ped(
            id,
            o + V2::new(0.5 * f64::from(k), 0.0),
            1.0,
            id as u64,
        ));
    }
    w.world.crowd.peds.sort_by_key(|p| p.id);
    let (spot, c) = intervention_spot(&w.world, &w.route, o);
    assert!(c >= CLEARANCE_M);
    assert!((spot.y - o.y).abs() < 1e-9, "on the route line");
    assert!((spot.x - o.x).abs() > 3.0, "past the queue");
    let r = w.world.cfg.ego.radius;
    for q in &w.world.crowd.peds {
        assert!((q.pos - spot).norm() - r - q.radius >= CLEARANCE_M);
    }
    assert!(w.world.scene.nearest_wall(spot).0 - r >= CLEARANCE_M);
    assert!((clearance(&w.world, spot) - c).abs() < 1e-12);
    // And in closed loop through a crowd, every intervention of zero steering lands clear.
    let mut z = ZeroSteering;
    let (s, eps) = run_closed_loop(
        &mut z,
        &LoopSpec::table3(true, 20.0),
        1,
        4,
        None,
        &mut |_, _| {},
    )
    .unwrap();
    assert!(s.infractions > 0);
    for i in &eps[0].infractions {
        assert!(i.reset_clearance_m >= CLEARANCE_M, "{i:?}");
    }
}

/// A street without a crowd, the ego at (0, 0) heading along it, a slower pedestrian 5 m ahead
/// in its lane and a faster one in another lane. The pedestrians ignore the ego (otherwise the
/// one ahead steps aside and even s ≡ 0 gets past it).
fn two_pedestrians() -> SteeredWorld {
    let spec = LoopSpec::table3(false, 20.0);
    let mut w = SteeredWorld::new(loop_config(&spec, 0).unwrap());
    w.world.ego.pos = V2::ZERO;
    w.world.ego.heading = 0.0;
    w.world.ego.vel = V2::new(1.2, 0.0);
    w.route.origin = V2::ZERO;
    w.world.set_ego_invisible(true);
    w.world.crowd.peds = vec![
        ped(1, V2::new(5.0, 0.0), 0.9, 1),
        ped(2, V2::new(2.0, -3.0), 1.5, 2),
    ];
    w
}

#[test]
fn the_overtaking_detector_counts_one_scripted_pass() {
    let e = two_pedestrians()
        .run(&mut ExpertSteering, 20.0, "scripted", 0)
        .unwrap();
    assert!(e.infractions.is_empty(), "{:?}", e.infractions);
    assert_eq!(e.attempts.len(), 1, "{:?}", e.attempts);
    assert_eq!(e.open_attempts, 0);
    let a = &e.attempts[0];
    assert_eq!((a.target, a.outcome), (1, AttemptOutcome::Success));
    assert!(a.end_s > a.start_s);
    // Without steering the same pass runs into the pedestrian's back.
    let z = two_pedestrians()
        .run(&mut ZeroSteering, 20.0, "scripted", 0)
        .unwrap();
    assert_eq!(z.successes(), 0, "{:?}", z.attempts);
    assert!(z
        .attempts
        .iter()
        .any(|a| a.target == 1 && a.outcome == AttemptOutcome::Infraction));
    assert!(z.count(InfractionKind::Pedestrian) >= 1);
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let spec = LoopSpec::table3(true, 4.0);
    let mut p = ZeroSteering;
    let (a, ea) = run_closed_loop(&mut p, &spec, 2, 10, Some(dir.path()), &mut |_, _| {}).unwrap();
    let f = gazenav_drive::steering::loop_episode_path(dir.path(), "zero", "crowd", 11);
    assert!(f.exists());
    std::fs::remove_file(&f).unwrap();
    let (b, eb) = run_closed_loop(&mut p, &spec, 2, 10, Some(dir.path()), &mut |_, _| {}).unwrap();
    assert!(f.exists());
    let strip = |v: Vec<gazenav_drive::steering::LoopEpisode>| {
        v.into_iter()
            .map(|e| gazenav_drive::steering::LoopEpisode { wall_s: 0.0, ..e })
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(ea), strip(eb));
    assert_eq!(
        (a.distance_m, a.infractions, a.episodes),
        (b.distance_m, b.infractions, b.episodes)
    );
}
