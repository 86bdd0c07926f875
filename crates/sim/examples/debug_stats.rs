use gazenav_data::{Recording, Scenario};
use gazenav_sim::participant::Participant;
use gazenav_sim::scene::Scene;
use gazenav_sim::stats::{gaze_leads_heading, recording_stats};
use gazenav_sim::{simulate_recording, SimConfig};

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let sc: Scenario = a[1].parse().unwrap();
    let gain: f64 = a[2].parse()?;
    let scene = Scene::by_name(&a[3], 3).unwrap();
    let mut cfg = SimConfig::new(sc, scene, Participant::generate(0, 1), 60.0, 5);
    cfg.head.gain = gain;
    let t = std::time::Instant::now();
    let dir = simulate_recording(std::path::Path::new("/tmp/dbg"), "x", &cfg, &mut |_| {})?;
    let el = t.elapsed().as_secs_f64();
    let r = Recording::open(dir)?;
    println!("{:.1}x {:?}", 60.0 / el, recording_stats(&r)?);
    println!("{:?}", gaze_leads_heading(&[r])?);
    Ok(())
}
