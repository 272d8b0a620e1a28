//! `prism render --distributed` end to end (issue 23). Without the `mpi` feature the option
//! is refused in one line. With it, `mpirun -n 1, 2 and 3 --oversubscribe` renders every
//! tiled method, and the image (a .pfm: the floats themselves) and the checkpoint of a
//! progressive render are byte for byte those of one process with the same seed. When
//! `mpirun` is missing these tests say so and pass, except under CI (env `CI` set), where
//! they fail: CI installs OpenMPI (.ci/run).

mod common;

use common::assert_refused;

#[cfg(not(feature = "mpi"))]
#[test]
fn distributed_without_mpi_support_is_refused_in_one_line() {
    assert_refused(&["render", "cornell", "--distributed", "-o", "x.png"], "built without MPI support");
}

#[cfg(feature = "mpi")]
mod mpi {
    use super::*;
    use common::prism;
    use std::path::{Path, PathBuf};
    use std::process::{Command, Output, Stdio};
    use std::time::{Duration, Instant};

    fn scratch(name: &str) -> PathBuf {
        common::scratch_in("distributed", name)
    }

    /// Whether mpirun is here; without it the test passes with a reason, unless under CI.
    fn mpirun_available() -> bool {
        let ok = Command::new("mpirun")
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set but mpirun is missing: install openmpi-bin and libopenmpi-dev"
            );
            eprintln!("skipped: mpirun is not installed (apt-get install openmpi-bin libopenmpi-dev)");
        }
        ok
    }

    /// `mpirun -n ranks prism args` (as root too), killed after two minutes: a hang fails
    /// the test instead of stalling it.
    fn mpirun(ranks: usize, args: &[&str]) -> Output {
        let mut child = Command::new("mpirun")
            .args(["-n", &ranks.to_string(), "--oversubscribe"])
            .arg(env!("CARGO_BIN_EXE_prism"))
            .args(args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run mpirun");
        let t = Instant::now();
        while child.try_wait().expect("wait for mpirun").is_none() {
            if t.elapsed() > Duration::from_secs(120) {
                child.kill().ok();
                panic!("mpirun -n {ranks} {args:?} hung for two minutes");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        child.wait_with_output().expect("mpirun output")
    }

    fn read(p: &Path) -> Vec<u8> {
        std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    fn render_args<'a>(method: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
        let mut a = vec![
            "render",
            "cornell",
            "--method",
            method,
            "--width",
            "56",
            "--height",
            "40",
            "--spp",
            "4",
            "--seed",
            "11",
            "--threads",
            "1",
            "-q",
            "-o",
            out,
        ];
        a.extend_from_slice(extra);
        a
    }

    /// Every tiled method at 1, 2 and 3 ranks: the image's bytes equal one process's.
    #[test]
    fn distributed_images_equal_the_single_process_render_bit_for_bit() {
        if !mpirun_available() {
            return;
        }
        for method in ["raycast", "whitted", "path", "bdpt"] {
            let single = scratch(&format!("{method}-single.pfm"));
            let o = prism(&render_args(method, single.to_str().unwrap(), &[]));
            assert!(o.status.success(), "{method}: {}", String::from_utf8_lossy(&o.stderr));
            let want = read(&single);
            for ranks in [1, 2, 3] {
                let out = scratch(&format!("{method}-{ranks}.pfm"));
                std::fs::remove_file(&out).ok();
                let o = mpirun(ranks, &render_args(method, out.to_str().unwrap(), &["--distributed"]));
                assert!(
                    o.status.success(),
                    "{method} at {ranks} ranks: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                assert!(read(&out) == want, "{method} at {ranks} ranks differs from one process");
            }
        }
    }

    /// Progressive passes with checkpoints: the image and the checkpoint rank 0 writes are
    /// those of one process.
    #[test]
    fn distributed_progressive_render_and_checkpoint_equal_one_process() {
        if !mpirun_available() {
            return;
        }
        let prog = ["--pass-spp", "1", "--checkpoint", "0.001"];
        let single = scratch("prog-single.pfm");
        let o = prism(&render_args("bdpt", single.to_str().unwrap(), &prog));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let dist = scratch("prog-dist.pfm");
        let mut args = render_args("bdpt", dist.to_str().unwrap(), &prog);
        args.push("--distributed");
        let o = mpirun(2, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(read(&dist) == read(&single), "progressive image differs");
        let ckpt = |p: &Path| read(&PathBuf::from(format!("{}.ckpt", p.display())));
        assert!(ckpt(&dist) == ckpt(&single), "checkpoint differs");
    }

    /// Outside mpirun, and for methods not rendered by tiles, one line and exit 1.
    #[test]
    fn distributed_refusals_are_one_line() {
        assert_refused(
            &["render", "cornell", "--distributed", "-o", "x.png"],
            "not started by an MPI launcher",
        );
        if !mpirun_available() {
            return;
        }
        let out = scratch("refused.png");
        for (method, says) in [("sppm", "sppm"), ("raster", "only the ray tracers")] {
            let o = mpirun(
                1,
                &["render", "cornell", "--method", method, "--distributed", "-o", out.to_str().unwrap()],
            );
            assert!(!o.status.success(), "{method} accepted");
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains(says), "{method}: {err}");
        }
    }

    /// A 40 x 34 x 30 u8 volume (a soft ball and a dense bar across the middle, so every
    /// brick face cuts something), written for the raw reader; `dims` may be overridden.
    fn volume_file(name: &str, dims: [usize; 3]) -> PathBuf {
        let mut data = Vec::with_capacity(dims.iter().product());
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let p = [x as f32 - 18.0, y as f32 - 16.0, z as f32 - 14.0];
                    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    let ball = 220.0 * (1.0 - r / 12.0).clamp(0.0, 1.0);
                    let bar = if p[1].abs() < 3.0 && p[2].abs() < 2.0 { 250.0 } else { 0.0 };
                    data.push(f32::max(ball, bar) as u8);
                }
            }
        }
        let path = scratch(&format!("{name}_{}x{}x{}_uint8.raw", dims[0], dims[1], dims[2]));
        std::fs::write(&path, data).unwrap();
        path
    }

    /// The floats of a .pfm.
    fn pfm(p: &Path) -> Vec<f32> {
        let b = read(p);
        let mut lines = 0;
        let start = b.iter().position(|&c| {
            lines += (c == b'\n') as usize;
            lines == 3
        });
        b[start.expect("pfm header") + 1..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    /// Sort-last renders at 1 to 4 ranks against one process, from three directions: 1 rank
    /// is exact, more are within 4/255 per channel (what per-brick early ray termination
    /// costs; 0.02/255 without it, see crates/distributed/tests/sortlast.rs).
    #[test]
    fn distributed_volume_renders_match_one_process() {
        if !mpirun_available() {
            return;
        }
        let vol = volume_file("blob", [40, 34, 30]);
        let v = vol.to_str().unwrap();
        for az in ["0", "130", "250"] {
            let base = ["volume", "render", v, "--size", "64x48", "--azimuth", az, "--elevation", "25", "-q"];
            let single = scratch(&format!("vol-{az}-single.pfm"));
            let mut a = base.to_vec();
            a.extend(["-o", single.to_str().unwrap()]);
            let o = prism(&a);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let want = pfm(&single);
            for ranks in 1..=4 {
                let out = scratch(&format!("vol-{az}-{ranks}.pfm"));
                std::fs::remove_file(&out).ok();
                let mut a = base.to_vec();
                a.extend(["-o", out.to_str().unwrap(), "--distributed", "--threads", "1"]);
                let o = mpirun(ranks, &a);
                assert!(o.status.success(), "{ranks} ranks: {}", String::from_utf8_lossy(&o.stderr));
                let got = pfm(&out);
                assert_eq!(got.len(), want.len());
                let max = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                if ranks == 1 {
                    assert_eq!(max, 0.0, "1 rank differs from one process");
                }
                assert!(max < 4.0 / 255.0, "{ranks} ranks from azimuth {az}: {} / 255", max * 255.0);
            }
        }
    }

    /// More bricks than the volume has cells, and methods sort-last does not composite,
    /// are refused.
    #[test]
    fn distributed_volume_refusals() {
        let vol = volume_file("tiny", [2, 2, 3]);
        let v = vol.to_str().unwrap();
        assert_refused(
            &["volume", "render", v, "--method", "splat", "--distributed"],
            "raycast in composite mode",
        );
        assert_refused(&["volume", "render", v, "--distributed"], "not started by an MPI launcher");
        if !mpirun_available() {
            return;
        }
        let out = scratch("tiny.png");
        let o = mpirun(3, &["volume", "render", v, "--distributed", "-q", "-o", out.to_str().unwrap()]);
        assert!(!o.status.success(), "a 2x2x3 volume split in 3 was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("too small to split into 3 bricks"), "{err}");
    }
}
