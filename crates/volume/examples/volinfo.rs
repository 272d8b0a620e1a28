//! Prints what each volume given on the command line loads as.
use std::path::Path;
use std::time::Instant;

use prism_volume::{RawHint, load_volume};

fn main() {
    for arg in std::env::args().skip(1) {
        let t = Instant::now();
        match load_volume(Path::new(&arg), &RawHint::default()) {
            Ok(v) => {
                let dt = t.elapsed();
                let (lo, hi) = v.value_range();
                println!(
                    "{arg}: {:?} {} range {lo}..{hi} spacing {} origin {} mapped {} in {:.1} ms",
                    v.dims(),
                    v.scalar_type(),
                    v.spacing(),
                    v.origin(),
                    v.is_mapped(),
                    dt.as_secs_f64() * 1e3
                );
            }
            Err(e) => println!("{arg}: error: {e}"),
        }
    }
}
