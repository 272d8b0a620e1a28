//! `prism render --method path --wavefront`: the wavefront core writes the scalar core's
//! image (on the Cornell box, to the byte, in one pass and in progressive passes), `--stats`
//! says which core ran, and other methods refuse the option in one line.

mod common;
use common::{assert_refused, prism, scratch_in};

fn render(out: &std::path::Path, extra: &[&str]) -> String {
    let mut args =
        vec!["render", "cornell", "--method", "path", "--width", "32", "--height", "32", "--stats", "-o"];
    let out = out.to_str().unwrap();
    args.push(out);
    args.extend_from_slice(extra);
    let o = prism(&args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{args:?}: {err}");
    err
}

#[test]
fn wavefront_core_writes_the_scalar_image() {
    let dir = |name: &str| scratch_in("wavefront-cli", name);
    for (name, extra) in [("one", &["--spp", "4"][..]), ("passes", &["--spp", "4", "--pass-spp", "2"][..])] {
        let (a, b) = (dir(&format!("{name}-scalar.pfm")), dir(&format!("{name}-wavefront.pfm")));
        let said = render(&a, extra);
        assert!(said.contains("path core: scalar"), "{said}");
        let said = render(&b, &[extra, &["--wavefront"]].concat());
        assert!(said.contains("path core: wavefront"), "{said}");
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{name}: the images differ");
    }
}

#[test]
fn wavefront_falls_back_and_says_why_and_other_methods_refuse_it() {
    let out = scratch_in("wavefront-cli-smoke", "smoke.png");
    let o = prism(&[
        "render",
        "smoke",
        "--method",
        "path",
        "--wavefront",
        "--stats",
        "--spp",
        "1",
        "--width",
        "16",
        "--height",
        "16",
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("path core: scalar (the wavefront core does not trace participating media)"),
        "{err}"
    );
    for method in ["whitted", "raster", "bsp"] {
        assert_refused(
            &["render", "cornell", "--method", method, "--wavefront"],
            "--wavefront needs --method path",
        );
    }
}
