use gazenav_data::Scenario;
use gazenav_sim::gaze::GazeTarget;
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::{SimConfig, World};

fn main() {
    let scene = std::env::args().nth(1).unwrap_or("street-15m".into());
    let cfg = SimConfig::new(Scenario::Crossing, Scene::by_name(&scene, 3).unwrap(), Participant::generate(0, 1), 120.0, 5);
    let mut cfg = cfg; if let Ok(s) = std::env::var("SW") { cfg.ego.social_weight = s.parse().unwrap(); }
    let mut cfg2 = cfg.clone();
    if let gazenav_sim::config::BehaviourParams::Crossing(ref mut c) = cfg2.behaviour {
        let e = |k: &str, d: f64| std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
        c.max_veer_deg = e("MAXV", c.max_veer_deg);
        c.hold_s = e("HOLD", c.hold_s);
        c.return_rate_deg_s = e("RET", c.return_rate_deg_s);
        c.min_veer_deg = e("MINV", c.min_veer_deg);
        c.max_step_deg = e("STEP", c.max_step_deg);
        c.react_rate_deg_s = e("REACT", c.react_rate_deg_s);
        c.latency_s = e("LAT", c.latency_s);
        if let Ok(t) = std::env::var("TAU") { cfg2.ego.tau = t.parse().unwrap(); }
    }
    let cfg = cfg2;
    let mut w = World::new(cfg);
    let mut next = 0;
    let mut heading = vec![];
    let mut fixes = vec![]; // (tick, role?, v_lat)
    let mut last_fid = None;
    while w.tick() < 24000 {
        let s = w.step_gaze();
        heading.push(w.ego.heading);
        if std::env::var("DBG").is_ok() && w.tick() % 20 == 0 && w.tick() < 6000 { eprintln!("   t={:.1} ego_heading={:.1} fix={:?}", w.tick() as f64 / 200.0, w.ego.heading.to_degrees(), w.gaze.fixated_ped()); }
        if s.fixation_id.is_some() && s.fixation_id != last_fid {
            last_fid = s.fixation_id;
            if let GazeTarget::Ped { id, role, .. } = w.gaze.target() {
                if let Some(v) = w.visible().iter().find(|v| v.id == id) {
                    let f = w.ego.forward();
                    let vlat = v.vel.dot(f.left());
                    fixes.push((w.tick() as usize, role.is_some(), vlat));
                }
            }
        }
        if w.tick() == w.frame_tick(next) { next += 1; let _ = w.render(); }
        w.advance();
    }
    let wrap = |a: f64| { let mut a = a % std::f64::consts::TAU; if a > std::f64::consts::PI { a -= std::f64::consts::TAU } else if a < -std::f64::consts::PI { a += std::f64::consts::TAU } a };
    let mut tot = (0, 0);
    for role in [true, false] {
        let (mut n, mut ag, mut zero, mut big) = (0, 0, 0, 0);
        for &(t, r, vl) in &fixes {
            if r != role || vl.abs() < 0.3 || t + 200 >= heading.len() { continue }
            let d = wrap(heading[t + 200] - heading[t]);
            if d.abs() < 2f64.to_radians() { zero += 1; continue }
            if d.abs() > 60f64.to_radians() { big += 1; continue }
            n += 1; if d.signum() == -vl.signum() { ag += 1 }
        }
        tot.0 += n; tot.1 += ag;
        println!("interest={role}: n {n} agree {:.2} (zero {zero}, big {big})", ag as f64 / n.max(1) as f64);
    }
    println!("overall {:.3} n {}", tot.1 as f64 / tot.0 as f64, tot.0);
}
