//! Ray casting against analytic answers: Beer-Lambert through slabs, the MIP disc of a
//! ball, colour bleeding of non-premultiplied interpolation, early termination and
//! empty-space skipping, Marschner-Lobb convergence, pre-integration, and the light vector
//! of the shading.

mod render_common;

use glam::{Vec2, Vec3};
use prism_core::{Camera, CameraKind};
use prism_volume::Volume;
use prism_volume::render::{
    Classify, Light, Mode, OrbitCamera, PreparedVolume, RayCastSettings, RenderOutput, Shading,
    ShearWarpSettings, raycast, shear_warp,
};
use prism_volume::transfer::{PreIntegrated, TransferFunction};
use render_common::{dump, marschner_lobb};

/// The parametric interval where the ray through pixel `(x, y)` is inside the box
/// `[0, top]` (world = voxel coordinates here).
fn clip(cam: &Camera, x: usize, y: usize, top: Vec3) -> Option<(Vec3, Vec3, f32, f32)> {
    let r = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.0);
    let (o, d) = (Vec3::from(r.origin), Vec3::from(r.dir));
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-9 {
            if o[a] < 0.0 || o[a] > top[a] {
                return None;
            }
            continue;
        }
        let (mut p, mut q) = (-o[a] / d[a], (top[a] - o[a]) / d[a]);
        if p > q {
            std::mem::swap(&mut p, &mut q);
        }
        t0 = t0.max(p);
        t1 = t1.min(q);
    }
    (t1 > t0).then_some((o, d, t0, t1))
}

fn constant_opacity(alpha: f32) -> TransferFunction {
    TransferFunction::from_tables(vec![(0.0, [1.0, 1.0, 1.0])], vec![(0.0, alpha), (1.0, alpha)]).unwrap()
}

#[test]
fn a_constant_slab_is_beer_lambert_at_any_step() {
    // Every ray through a volume of constant density sigma = -ln(1 - alpha) per voxel
    // length must come out 1 - exp(-sigma L), L its length inside the box.
    let v = Volume::from_fn([20, 24, 16], |_, _, _| 0.5f32);
    let top = Vec3::new(19.0, 23.0, 15.0);
    let pv = PreparedVolume::new(v);
    let alpha = 0.08f32;
    let tf = constant_opacity(alpha);
    let sigma = -(1.0 - alpha).ln();
    for (i, cam) in [
        OrbitCamera::new(25.0, 30.0).camera(&pv, 48, 48),
        OrbitCamera::new(0.0, 90.0).orthographic().camera(&pv, 32, 32),
    ]
    .iter()
    .enumerate()
    {
        for step in [1.0f32, 0.7, 0.3, 0.1] {
            let out = raycast::render(
                &pv,
                &tf,
                cam,
                &RayCastSettings::default().with_step(step).with_early_termination(None),
            );
            let mut worst = 0.0f32;
            let mut n = 0;
            for y in 0..cam.height as usize {
                for x in 0..cam.width as usize {
                    let want =
                        clip(cam, x, y, top).map_or(0.0, |(_, _, t0, t1)| 1.0 - (-sigma * (t1 - t0)).exp());
                    n += (want > 0.0) as usize;
                    worst = worst.max((out.alpha(x, y) - want).abs());
                }
            }
            assert!(n > 200, "camera {i}: only {n} pixels see the slab");
            assert!(worst < 2e-4, "camera {i}, step {step}: opacity off by {worst}");
        }
    }
}

#[test]
fn slab_error_shrinks_with_the_step() {
    // A slab z = 8..=23 of value 1 in a volume of 0, the transfer function's opacity
    // linear in the value (0.2 at 1 per voxel length), seen along a ray tilted by 15
    // degrees. The trilinear value ramps over z in [7, 8] and [23, 24], so the optical
    // depth along a ray of direction d is (15 sigma_1 + 2 R) / |d_z| with
    // sigma(v) = -ln(1 - a v) and R = the integral of sigma over one ramp,
    // ((1 - a) ln(1 - a) + a) / a. The midpoint samples miss the kinks of the ramps: the
    // error falls with the step.
    let v = Volume::from_fn([64, 64, 32], |_, _, z| if (8..=23).contains(&z) { 1.0f32 } else { 0.0 });
    let top = Vec3::new(63.0, 63.0, 31.0);
    let pv = PreparedVolume::new(v);
    let a = 0.2f32;
    let tf = TransferFunction::grey_ramp(0.0, 1.0, a);
    let ramp = ((1.0 - a) * (1.0 - a).ln() + a) / a;
    let tau_z = 15.0 * -(1.0 - a).ln() + 2.0 * ramp;
    let cam = OrbitCamera::new(10.0, 75.0).orthographic().camera(&pv, 48, 48);
    let mut errors = Vec::new();
    for step in [1.0f32, 0.5, 0.25, 0.125] {
        let out = raycast::render(
            &pv,
            &tf,
            &cam,
            &RayCastSettings::default().with_step(step).with_early_termination(None),
        );
        let (mut sum, mut n) = (0.0f64, 0usize);
        for y in 0..48 {
            for x in 0..48 {
                let Some((o, d, t0, t1)) = clip(&cam, x, y, top) else { continue };
                // Only rays through the top and bottom faces.
                let (p0, p1) = (o + d * t0, o + d * t1);
                if (p0.z - 31.0).abs() > 1e-3 || p1.z.abs() > 1e-3 {
                    continue;
                }
                let want = 1.0 - (-tau_z / d.z.abs()).exp();
                sum += (out.alpha(x, y) - want).abs() as f64;
                n += 1;
            }
        }
        assert!(n > 300, "{n} rays through both faces");
        errors.push((sum / n as f64) as f32);
    }
    eprintln!("slab mean |opacity error| at steps 1, 1/2, 1/4, 1/8: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < w[0], "error did not shrink: {errors:?}");
    }
    assert!(errors[0] < 5e-3 && errors[3] < 2e-4, "{errors:?}");
}

/// A ball of one value (1) with a one-voxel linear edge whose 0.5 level is at `radius`.
fn ball(n: usize, radius: f32) -> Volume<f32> {
    let c = Vec3::splat((n - 1) as f32 * 0.5);
    Volume::from_fn([n, n, n], |x, y, z| {
        let d = (Vec3::new(x as f32, y as f32, z as f32) - c).length();
        (radius - d + 0.5).clamp(0.0, 1.0)
    })
}

#[test]
fn mip_of_a_ball_is_a_disc_of_its_radius() {
    let radius = 10.0f32;
    let pv = PreparedVolume::new(ball(33, radius));
    let tf = TransferFunction::grey_ramp(0.0, 1.0, 1.0);
    let (w, h) = (128usize, 128usize);
    let cam = OrbitCamera::new(37.0, 23.0).orthographic().camera(&pv, w as u32, h as u32);
    let CameraKind::Orthographic { size } = cam.kind else { unreachable!() };
    let pixel = size / w as f32;
    for ess in [false, true] {
        let s =
            RayCastSettings::default().with_mode(Mode::Mip).with_step(0.25).with_empty_space_skipping(ess);
        let out = raycast::render(&pv, &tf, &cam, &s);
        dump("mip_ball", &out);
        let centre = Vec2::new(w as f32, h as f32) * 0.5;
        let mut inside = 0usize;
        for y in 0..h {
            for x in 0..w {
                let g = out.image.get(x, y).x;
                let rho = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - centre).length() * pixel;
                if g >= 0.5 {
                    inside += 1;
                }
                // Edge pixels: clearly inside or outside by a pixel and a half.
                if rho < radius - 1.5 * pixel {
                    assert!(g > 0.5, "pixel ({x}, {y}) at {rho} voxels from the centre is {g}");
                }
                if rho > radius + 1.5 * pixel {
                    assert!(g < 0.5, "pixel ({x}, {y}) at {rho} voxels from the centre is {g}");
                }
                if rho < radius - 1.0 {
                    assert!(g > 0.99, "inner pixel ({x}, {y}) is {g}");
                }
            }
        }
        let r_est = (inside as f32 / std::f32::consts::PI).sqrt() * pixel;
        eprintln!("MIP disc radius {r_est} (want {radius}), ESS {ess}, {:?}", out.stats);
        assert!((r_est - radius).abs() < 0.1, "disc radius {r_est}, want {radius}");
    }
}

#[test]
fn premultiplied_interpolation_does_not_bleed() {
    // Red opaque material (value 1, x <= 15) next to "air" (value 0) whose colour is green
    // but whose opacity is 0. Looking from the air side, interpolating colours and
    // opacities separately drags green into the boundary samples; interpolating
    // opacity-weighted colours (or classifying after interpolation) shows no green.
    let v = Volume::from_fn([32, 24, 24], |x, _, _| if x <= 15 { 1.0f32 } else { 0.0 });
    let pv = PreparedVolume::new(v);
    let tf = TransferFunction::from_tables(
        vec![
            (0.0, [0.0, 0.9, 0.0]),
            (0.45, [0.0, 0.9, 0.0]),
            (0.55, [0.9, 0.0, 0.0]),
            (1.0, [0.9, 0.0, 0.0]),
        ],
        vec![(0.0, 0.0), (0.45, 0.0), (0.55, 0.6), (1.0, 0.6)],
    )
    .unwrap();
    let cam = OrbitCamera::new(90.0, 0.0).orthographic().camera(&pv, 40, 40);
    let bleed = |c: Classify| {
        let out =
            raycast::render(&pv, &tf, &cam, &RayCastSettings::default().with_step(0.25).with_classify(c));
        dump(&format!("bleed_{c:?}"), &out);
        let (mut r, mut g) = (0.0f64, 0.0f64);
        for p in &out.rgba {
            r += p.x as f64;
            g += p.y as f64;
        }
        assert!(r > 10.0, "{c:?}: the red material is not visible");
        (g / r) as f32
    };
    let straight = bleed(Classify::PreStraight);
    let premult = bleed(Classify::PrePremultiplied);
    let post = bleed(Classify::Post);
    eprintln!("green/red: straight {straight}, premultiplied {premult}, post-classified {post}");
    assert!(straight > 0.1, "straight interpolation should bleed green, got {straight}");
    assert!(premult < 1e-6, "premultiplied interpolation bled green: {premult}");
    assert!(post < 1e-6, "post-classification bled green: {post}");
}

/// Blobs with the lowest values transparent, so that bricks can be skipped.
fn skipping_scene() -> (PreparedVolume, TransferFunction, Camera) {
    let pv = PreparedVolume::new(render_common::blobs(48));
    let tf = TransferFunction::from_tables(
        vec![(0.0, [0.2, 0.3, 0.9]), (0.5, [1.0, 1.0, 1.0]), (1.0, [1.0, 0.2, 0.1])],
        vec![(0.0, 0.0), (0.25, 0.0), (0.6, 0.5), (1.0, 0.9)],
    )
    .unwrap();
    let cam = OrbitCamera::new(20.0, 25.0).camera(&pv, 80, 80);
    (pv, tf, cam)
}

#[test]
fn early_termination_and_empty_space_skipping_keep_the_image() {
    let (pv, tf, cam) = skipping_scene();
    let render_with = |et: Option<f32>, ess: bool, shading: Option<Shading>| {
        let mut s = RayCastSettings::default()
            .with_step(0.5)
            .with_early_termination(et)
            .with_empty_space_skipping(ess);
        s.shading = shading;
        raycast::render(&pv, &tf, &cam, &s)
    };
    // Shaded: colours reach ambient + diffuse + specular = 1.2.
    let render = |et: Option<f32>, ess: bool| render_with(et, ess, Some(Shading::default()));
    let plain = render(None, false);
    let ess = render(None, true);
    let et = render(Some(0.99), false);
    let both = render(Some(0.99), true);
    // Unshaded, colours at most 1.
    let flat = render_with(None, false, None);
    let strict = render_with(Some(1.0 - 1.0 / 255.0), true, None);
    dump("skip_plain", &plain);
    for (name, o, base) in
        [("ess", &ess, &plain), ("et", &et, &plain), ("both", &both, &plain), ("strict", &strict, &flat)]
    {
        eprintln!(
            "{name}: max diff {:.5}, mean {:.6}; samples {} of {} ({:.1}% saved by ESS, {:.1}% by ET, {} rays terminated)",
            o.max_abs_diff(base),
            o.mean_abs_diff(base),
            o.stats.samples,
            base.stats.samples,
            100.0 * o.stats.empty_share(),
            100.0 * o.stats.early_share(),
            o.stats.terminated_early
        );
    }
    assert_eq!(plain.stats.skipped_empty + plain.stats.skipped_early, 0);
    // Skipping bricks that map to zero opacity changes nothing at all.
    assert!(ess.max_abs_diff(&plain) < 1e-6, "ESS changed the image by {}", ess.max_abs_diff(&plain));
    assert!(ess.stats.samples * 10 < plain.stats.samples * 8, "ESS saved too little: {:?}", ess.stats);
    assert_eq!(ess.stats.positions(), plain.stats.positions());
    // Early termination at opacity A changes a pixel by at most (1 - A) times the
    // brightest colour behind it: 1% of 1.2 at 0.99, and at 1 - 1/255 of unshaded colours
    // (at most 1) by at most 1/255.
    assert!(et.max_abs_diff(&plain) <= 0.01 * 1.2, "{}", et.max_abs_diff(&plain));
    assert!(both.mean_abs_diff(&plain) < 1.0 / 255.0);
    assert!(strict.max_abs_diff(&flat) <= 1.0 / 255.0, "{}", strict.max_abs_diff(&flat));
    assert!(
        et.stats.terminated_early > 100 && et.stats.samples < plain.stats.samples * 9 / 10,
        "{:?}",
        et.stats
    );
    assert!(both.stats.samples < et.stats.samples.min(ess.stats.samples));
    assert_eq!(both.stats.positions(), plain.stats.positions());

    // The same for shear-warp.
    let sw = |et: Option<f32>, ess: bool| {
        let s = ShearWarpSettings {
            early_termination: et,
            empty_space_skipping: ess,
            ..ShearWarpSettings::default()
        };
        shear_warp::render(&pv, &tf, &cam, &s)
    };
    let (p, fast) = (sw(None, false), sw(Some(1.0 - 1.0 / 255.0), true));
    eprintln!(
        "shear-warp: max diff {}, samples {} -> {}",
        fast.max_abs_diff(&p),
        p.stats.samples,
        fast.stats.samples
    );
    assert!(fast.max_abs_diff(&p) <= 1.0 / 255.0);
    assert!(fast.stats.samples * 10 < p.stats.samples * 8);
}

#[test]
fn marschner_lobb_error_falls_with_the_step() {
    let pv = PreparedVolume::new(marschner_lobb(41));
    let tf = TransferFunction::ramp(0.0, 1.0, 0.25);
    let cam = OrbitCamera::vtk().camera(&pv, 96, 96);
    let go = |step: f32| {
        raycast::render(
            &pv,
            &tf,
            &cam,
            &RayCastSettings::default().with_step(step).with_early_termination(None),
        )
    };
    let reference = go(1.0 / 32.0);
    dump("ml41", &reference);
    let mut errs = Vec::new();
    for step in [2.0f32, 1.0, 0.5, 0.25] {
        errs.push(go(step).mean_abs_diff(&reference));
    }
    eprintln!("Marschner-Lobb 41^3 mean |diff| from step 1/32 at steps 2, 1, 1/2, 1/4: {errs:?}");
    for w in errs.windows(2) {
        assert!(w[1] < 0.7 * w[0], "error did not fall enough: {errs:?}");
    }
    assert!(errs[3] < 1e-3, "{errs:?}");
}

#[test]
fn pre_integration_catches_a_thin_band_at_a_coarse_step() {
    // A value ramp along z and a transfer function that is opaque only in a band 0.03
    // wide (about one voxel): at a step of two voxels, point sampling misses the band on
    // many rays (banding); pre-integrated segments do not.
    let v = Volume::from_fn([32, 32, 32], |x, y, z| (z as f32 + 0.3 * x as f32 + 0.2 * y as f32) / 46.5);
    let pv = PreparedVolume::new(v);
    let tf = TransferFunction::from_tables(
        vec![(0.0, [1.0, 0.8, 0.3])],
        vec![(0.0, 0.0), (0.485, 0.0), (0.5, 0.7), (0.515, 0.0), (1.0, 0.0)],
    )
    .unwrap();
    let cam = OrbitCamera::new(30.0, 50.0).camera(&pv, 64, 64);
    let render = |step: f32, pi: bool| {
        let mut s = RayCastSettings::default().with_step(step).with_early_termination(None);
        if pi {
            s.preintegrated = Some(std::sync::Arc::new(PreIntegrated::new(&tf, 512, step)));
        }
        raycast::render(&pv, &tf, &cam, &s)
    };
    let reference = render(1.0 / 32.0, false);
    let point = render(2.0, false);
    let pre = render(2.0, true);
    let (e_point, e_pre) = (point.mean_abs_diff(&reference), pre.mean_abs_diff(&reference));
    eprintln!("thin band at step 2: point sampling |diff| {e_point}, pre-integrated {e_pre}");
    assert!(e_pre * 4.0 < e_point, "pre-integration should be far closer: {e_pre} vs {e_point}");
    // Pre-integration with empty-space skipping gives the same image.
    let mut s = RayCastSettings::default()
        .with_step(2.0)
        .with_early_termination(None)
        .with_empty_space_skipping(false);
    s.preintegrated = Some(std::sync::Arc::new(PreIntegrated::new(&tf, 512, 2.0)));
    let no_ess = raycast::render(&pv, &tf, &cam, &s);
    assert!(no_ess.max_abs_diff(&pre) < 1e-6);
}

/// A floor: value 1 below z = 10, 0 above, with a linear edge; its gradient points down,
/// so the normal is +z.
fn floor() -> PreparedVolume {
    PreparedVolume::new(Volume::from_fn([48, 48, 24], |_, _, z| (10.5 - z as f32).clamp(0.0, 1.0)))
}

fn shade_floor(light: Light, diffuse: f32, specular: f32, cam: &Camera) -> RenderOutput {
    let pv = floor();
    let tf = TransferFunction::from_tables(vec![(0.0, [1.0; 3])], vec![(0.0, 1.0)]).unwrap();
    let shading = Shading {
        ambient: 0.0,
        diffuse,
        specular,
        shininess: 1.0,
        two_sided: false,
        light,
        light_color: glam::Vec3::ONE,
    };
    let s =
        RayCastSettings::default().with_mode(Mode::Iso { value: 0.5 }).with_step(0.5).with_shading(shading);
    raycast::render(&pv, &tf, cam, &s)
}

#[test]
fn shading_uses_the_light_vector_from_the_sample() {
    let pv = floor();
    // Straight down on the floor (orthographic): V = +z everywhere.
    let cam = Camera::look_at(
        CameraKind::Orthographic { size: 40.0 },
        Vec3::new(23.5, 23.5, 60.0),
        Vec3::new(23.5, 23.5, 0.0),
        Vec3::Y,
        40,
        40,
    )
    .unwrap();
    let _ = pv;
    let centre = |o: &RenderOutput| o.image.get(20, 20).x;
    // Headlight: L = V = N.
    assert!((centre(&shade_floor(Light::Headlight, 1.0, 0.0, &cam)) - 1.0).abs() < 1e-3);
    // A distant light 60 degrees off the normal: diffuse cos 60 = 0.5, and the half vector
    // is 30 degrees off: specular cos 30.
    let dir = Vec3::new(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos());
    let d = shade_floor(Light::Directional(dir), 1.0, 0.0, &cam);
    assert!((centre(&d) - 0.5).abs() < 1e-3, "{}", centre(&d));
    let s = shade_floor(Light::Directional(dir), 0.0, 1.0, &cam);
    assert!((centre(&s) - 30f32.to_radians().cos()).abs() < 1e-3, "{}", centre(&s));
    // A point light 10 above the floor over pixel (20, 20): each pixel gets the cosine of
    // the direction from its own surface point to the light.
    let light = Vec3::new(24.0, 23.0, 20.0);
    let out = shade_floor(Light::Point(light), 1.0, 0.0, &cam);
    let mut checked = 0;
    for (x, y) in [(20, 20), (5, 20), (35, 33), (10, 2)] {
        let r = cam.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::splat(0.5), 0.0);
        let p = Vec3::from(r.origin) + Vec3::from(r.dir) * ((Vec3::from(r.origin).z - 10.0) / -r.dir.z);
        let want = (light - p).normalize().z;
        let got = out.image.get(x, y).x;
        assert!((got - want).abs() < 2e-3, "pixel ({x}, {y}): {got}, want {want}");
        checked += 1;
    }
    assert_eq!(checked, 4);
}

#[test]
fn iso_surface_of_a_ball_has_its_radius() {
    let radius = 9.0f32;
    let pv = PreparedVolume::new(ball(29, radius));
    let tf = TransferFunction::grey_ramp(0.0, 1.0, 1.0);
    let cam = OrbitCamera::new(-20.0, 40.0).orthographic().camera(&pv, 100, 100);
    let CameraKind::Orthographic { size } = cam.kind else { unreachable!() };
    let pixel = size / 100.0;
    let mut images = Vec::new();
    for ess in [false, true] {
        let s = RayCastSettings::default()
            .with_mode(Mode::Iso { value: 0.5 })
            .with_step(0.8)
            .with_shading(Shading::default())
            .with_empty_space_skipping(ess);
        let out = raycast::render(&pv, &tf, &cam, &s);
        dump("iso_ball", &out);
        let covered = out.rgba.iter().filter(|p| p.w > 0.5).count();
        let r_est = (covered as f32 / std::f32::consts::PI).sqrt() * pixel;
        assert!((r_est - radius).abs() < 0.12, "iso disc radius {r_est}, want {radius}");
        // Shaded with a headlight: brightest at the centre, darker toward the rim.
        assert!(out.image.get(50, 50).x > out.image.get(50, 50 + (radius / pixel) as usize - 3).x);
        images.push(out);
    }
    // Skipping bricks that cannot hold the iso value finds the same crossings.
    assert!(images[0].max_abs_diff(&images[1]) < 1e-5);
    assert!(images[1].stats.samples < images[0].stats.samples);
}

#[test]
fn average_and_mip_of_known_fields() {
    // A field that is 0.2 + 0.6 z / 15 along z: seen straight down, the average is 0.5 and
    // the maximum 0.8 on every ray.
    let pv = PreparedVolume::new(Volume::from_fn([12, 12, 16], |_, _, z| 0.2 + 0.6 * z as f32 / 15.0));
    let tf = TransferFunction::grey_ramp(0.0, 1.0, 1.0);
    let cam = OrbitCamera::new(0.0, 90.0).orthographic().camera(&pv, 32, 32);
    let avg =
        raycast::render(&pv, &tf, &cam, &RayCastSettings::default().with_mode(Mode::Average).with_step(0.3));
    let mip =
        raycast::render(&pv, &tf, &cam, &RayCastSettings::default().with_mode(Mode::Mip).with_step(0.3));
    let c = 16;
    assert!((avg.image.get(c, c).x - 0.5).abs() < 1e-4, "{}", avg.image.get(c, c).x);
    assert!((mip.image.get(c, c).x - 0.8).abs() < 0.012, "{}", mip.image.get(c, c).x);
    assert_eq!(avg.alpha(0, 0), 0.0, "a corner ray misses the volume");
}

#[test]
fn fast_pinhole_rays_match_the_camera() {
    // A thin lens of radius 0 is a pinhole that goes through the generic camera path; the
    // pinhole goes through the linear ray generator. Same image.
    let (pv, tf, cam) = skipping_scene();
    let CameraKind::Pinhole { fov } = cam.kind else { unreachable!() };
    let mut lens = cam.clone();
    lens.kind = CameraKind::ThinLens {
        fov,
        lens_radius: 0.0,
        focus_distance: 100.0,
        aperture: prism_core::Aperture::Disc,
    };
    let s = RayCastSettings::default().with_step(0.5).with_shading(Shading::default());
    let a = raycast::render(&pv, &tf, &cam, &s);
    let b = raycast::render(&pv, &tf, &lens, &s);
    assert!(a.max_abs_diff(&b) < 2e-3, "{}", a.max_abs_diff(&b));
    assert!(a.mean_abs_diff(&b) < 1e-5, "{}", a.mean_abs_diff(&b));
}

#[test]
fn pre_integration_at_step_1_against_sampling_at_step_a_quarter() {
    // The measurement: a sharp transfer function (an opaque band 4 values wide on
    // the engine's 0..255), rendered by post-classified sampling at step 0.25 (4x the
    // samples) and, at step 1, by point sampling and by the pre-integrated table. Both are
    // compared with a step of 1/16 as the truth.
    let Some(path) = prism_core::test_data::data_file("volumes/engine_256x256x128_uint8.raw") else { return };
    let pv =
        PreparedVolume::new(prism_volume::load_volume(&path, &prism_volume::RawHint::default()).unwrap());
    let tf = TransferFunction::from_tables(
        vec![(0.0, [0.9, 0.7, 0.4]), (255.0, [0.9, 0.7, 0.4])],
        vec![(0.0, 0.0), (178.0, 0.0), (180.0, 0.6), (182.0, 0.0), (255.0, 0.0)],
    )
    .unwrap();
    let cam = OrbitCamera::vtk().camera(&pv, 128, 128);
    let render = |step: f32, pi: bool| {
        let mut s = RayCastSettings::default().with_step(step);
        if pi {
            s.preintegrated = Some(std::sync::Arc::new(PreIntegrated::new(&tf, 256, step)));
        }
        raycast::render(&pv, &tf, &cam, &s)
    };
    let truth = render(1.0 / 16.0, false);
    let quarter = render(0.25, false);
    let point = render(1.0, false);
    let pre = render(1.0, true);
    let e = |o: &prism_volume::render::RenderOutput| (o.mean_abs_diff(&truth), o.max_abs_diff(&truth));
    let (eq, ep, epi) = (e(&quarter), e(&point), e(&pre));
    eprintln!(
        "engine, band 178..182: mean/max |RGBA - step 1/16|: step 0.25 {:.5}/{:.3} ({} samples), step 1 {:.5}/{:.3} ({}), pre-integrated step 1 {:.5}/{:.3} ({})",
        eq.0, eq.1, quarter.stats.samples, ep.0, ep.1, point.stats.samples, epi.0, epi.1, pre.stats.samples
    );
    eprintln!(
        "pre-integrated step 1 against step 0.25: mean {:.5}, max {:.3}",
        pre.mean_abs_diff(&quarter),
        pre.max_abs_diff(&quarter)
    );
    // Pre-integration at step 1 is far closer than point sampling at step 1, and as close as
    // sampling at 0.25 to within a factor 2, with a quarter of the positions.
    assert!(epi.0 * 3.0 < ep.0, "pre-integrated {epi:?} vs point sampling {ep:?}");
    assert!(epi.0 < 2.0 * eq.0 + 1e-3, "pre-integrated {epi:?} vs step 0.25 {eq:?}");
}
