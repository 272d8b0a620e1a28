//! The culling benchmark: each built-in world's camera path at 1280 x 720, with every stage
//! alone and together. `cargo run --release -p prism-raster --example raster_bench --
//! [WORLD...]`; `STEP=n` draws every nth frame, `CSV=file` writes per-frame statistics of
//! the last configuration of each world, `CITY_BLOCKS=n` builds an n x n block city.

use prism_raster::cull::{self, CullStats, Culler};
use prism_raster::{RasterOptions, worlds};
use std::io::Write;
use std::time::Instant;

fn main() {
    let mut names: Vec<String> = std::env::args().skip(1).collect();
    if names.is_empty() {
        names = worlds::WORLDS.iter().map(|w| w.0.to_string()).collect();
    }
    let step: usize = std::env::var("STEP").ok().and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let (width, height) = (worlds::WIDTH, worlds::HEIGHT);
    let options = RasterOptions::default();
    for name in &names {
        let start = Instant::now();
        let blocks = std::env::var("CITY_BLOCKS").ok().and_then(|s| s.parse().ok());
        let world = match blocks {
            Some(blocks) if name == "city" => {
                Some(worlds::city(&worlds::CityConfig { blocks, ..Default::default() }))
            }
            _ => worlds::world(name),
        };
        let Some(world) = world else {
            eprintln!("no world {name} (worlds: city, rooms, model)");
            std::process::exit(1);
        };
        let mut culler = Culler::new(world);
        let built = start.elapsed();
        let frames: Vec<usize> = (0..culler.world().path.len()).step_by(step).collect();
        let t = Instant::now();
        culler.precompute_pvs(&culler.world().path_at(width, height));
        println!(
            "{name}: {} objects, {} triangles; built in {:.2} s, PVS for the path's cells in {:.2} s",
            culler.scene().objects.len(),
            culler.scene().triangle_count(),
            built.as_secs_f64(),
            t.elapsed().as_secs_f64()
        );
        let configs = cull::bench_configs(&culler);
        let rows = cull::bench(&mut culler, width, height, &options, &configs, Some(&frames))
            .expect("valid cameras");
        print!(
            "{}",
            cull::format_table(&format!("{name} at {width}x{height}, {} frames", frames.len()), &rows)
        );
        if let Ok(path) = std::env::var("CSV") {
            let (_, last) = configs.last().expect("configurations");
            let stats = cull::run_path(&mut culler, width, height, &options, last, Some(&frames))
                .expect("valid cameras");
            let mut f = std::fs::File::create(format!("{path}.{name}.csv")).expect("a writable CSV file");
            writeln!(f, "frame,{}", CullStats::csv_header()).unwrap();
            for (k, s) in frames.iter().zip(&stats) {
                writeln!(f, "{k},{}", s.csv_row()).unwrap();
            }
        }
        println!();
    }
}
