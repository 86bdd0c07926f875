//! Table III's bounds: the shadow expert's own steering (upper) and s ≡ 0 (lower), in the
//! unseen street E3 with and without the crowd (gaze-modulated dropout, docs/drive.md), plus
//! the crowd with an invisible ego.
//!
//! ```text
//! cargo run --release -p gazenav-drive --example table3_bounds -- OUT [EPISODES] [SECONDS]
//! ```
//!
//! Episodes are written under `OUT/closed-loop/` (a rerun resumes); the rows go to
//! `OUT/table3-bounds.json` in `results.json`'s `table3` format.

use gazenav_drive::steering::{
    run_closed_loop, table3_text, ExpertSteering, LoopSpec, SteeringPolicy, Table3Row, ZeroSteering,
};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: table3_bounds OUT [EPISODES] [SECONDS]")?,
    );
    let episodes: usize = args.next().map_or(Ok(10), |a| a.parse())?;
    let seconds: f64 = args.next().map_or(Ok(30.0), |a| a.parse())?;
    let mut summaries = Vec::new();
    // The paper's two settings, and the crowd with an invisible ego (nobody steps aside).
    for (crowd, invisible) in [(false, false), (true, false), (true, true)] {
        let spec = LoopSpec {
            invisible,
            ..LoopSpec::table3(crowd, seconds)
        };
        let policies: [Box<dyn SteeringPolicy>; 2] =
            [Box::new(ExpertSteering), Box::new(ZeroSteering)];
        for mut p in policies {
            let name = p.name();
            let (s, _) =
                run_closed_loop(p.as_mut(), &spec, episodes, 0, Some(&out), &mut |i, n| {
                    eprint!("\r{name} {}: {i}/{n}", spec.setting());
                })?;
            eprintln!();
            summaries.push(s);
        }
    }
    print!("{}", table3_text(&summaries));
    for s in &summaries {
        if let Some(r) = s.real_time_factor {
            println!("{} {}: {:.1}× real time", s.model, s.setting, r);
        }
    }
    let rows: Vec<Table3Row> = summaries.iter().map(Table3Row::from).collect();
    std::fs::create_dir_all(&out)?;
    std::fs::write(
        out.join("table3-bounds.json"),
        serde_json::to_vec_pretty(&rows)?,
    )?;
    Ok(())
}
