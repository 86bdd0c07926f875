use gazenav_data::Scenario;
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::{SimConfig, World};
use std::collections::BTreeMap;

fn main() {
    let sc: Scenario = std::env::args().nth(1).unwrap_or("crossing".into()).parse().unwrap();
    let cfg = SimConfig::new(sc, Scene::street(15.0, 3), Participant::generate(0, 1), 30.0, 5);
    let mut w = World::new(cfg);
    let mut next = 0;
    let mut frames: Vec<(u64, Vec<u16>, Vec<u32>)> = vec![];
    let mut fix: BTreeMap<u32, (f64, f64, u32, u64, u64, Option<u32>)> = BTreeMap::new();
    while w.tick() < 6000 {
        let s = w.step_gaze();
        if let (Some(fid), Some(p)) = (s.fixation_id, s.point) {
            let e = fix.entry(fid).or_insert((0.0, 0.0, 0, w.tick(), 0, w.gaze.fixated_ped()));
            e.0 += p.0; e.1 += p.1; e.2 += 1; e.4 = w.tick();
        }
        if w.tick() == w.frame_tick(next) {
            next += 1;
            let _ = w.render();
            frames.push((w.tick(), w.renderer.slots.clone(), w.renderer.slot_ids.clone()));
        }
        w.advance();
    }
    let (mut ped, mut ped_on, mut ped_on_t, mut other_on) = (0, 0, 0, 0);
    for (fid, (sx, sy, n, t0, t1, tgt)) in &fix {
        let (x, y) = (sx / *n as f64, sy / *n as f64);
        let mid = (t0 + t1) / 2;
        let f = frames.iter().min_by_key(|f| (f.0 as i64 - mid as i64).abs()).unwrap();
        let on = if x >= 0.0 && y >= 0.0 && x < 160.0 && y < 120.0 { f.1[y as usize * 160 + x as usize] } else { 0 };
        let hit_id = (on > 0).then(|| f.2[on as usize - 1]);
        if tgt.is_some() { ped += 1; if on > 0 { ped_on += 1 } if hit_id == *tgt { ped_on_t += 1 } else { println!("fix {fid} tgt {tgt:?} mean ({x:.1},{y:.1}) n={n} hit {hit_id:?}") } } else if on > 0 { other_on += 1 }
    }
    println!("fixations {} ped-target {} on ped {} on target {} non-ped-target on ped {}", fix.len(), ped, ped_on, ped_on_t, other_on);
}
