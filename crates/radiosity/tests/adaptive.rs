//! Adaptive subdivision: the shadow pre-pass (rays from lights past occluder edges, section
//! 8.2 of the notes) and gradient refinement after a solve.

use std::time::Instant;

use glam::Vec3;
use prism_accel::Bvh;
use prism_core::shape::{InsideTest, Triangle, WatertightRay};
use prism_core::{Aabb, Ray, Rgb};
use prism_radiosity::adaptive::{
    Neighbours, RefineSettings, ShadowSettings, adapt, element_count, element_size_for, presubdivide_shadows,
    refine,
};
use prism_radiosity::{Discrete, Hierarchy, Polygon, SceneSurfaces, Sizes, scene_surfaces};
use prism_scene::builtin::builtin;
use prism_scene::{Material, Scene, Shape};

/// The brief's discretisation of the Cornell box, and the shadow pass's minimum size: two
/// levels below the elements.
const SIZES: Sizes = Sizes { patch: 0.5, element: 0.25 };
const MIN: f32 = 0.0625;

fn cornell() -> (Scene, SceneSurfaces, Hierarchy) {
    let scene = builtin("cornell").unwrap();
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let h = Hierarchy::build(&scene, input.clone(), SIZES).unwrap();
    (scene, input, h)
}

/// The surfaces made from the object called `name`.
fn surfaces_named(scene: &Scene, input: &SceneSurfaces, name: &str) -> Vec<u32> {
    let v: Vec<u32> = (0..input.surfaces.len() as u32)
        .filter(|&s| scene.objects[input.surfaces[s as usize].object as usize].name == name)
        .collect();
    assert!(!v.is_empty(), "no surface from {name}");
    v
}

fn inside(p: &Polygon, n: Vec3, q: Vec3) -> f32 {
    let v = p.vertices();
    (0..v.len())
        .map(|i| (v[(i + 1) % v.len()] - v[i]).cross(q - v[i]).dot(n) / v[i].distance(v[(i + 1) % v.len()]))
        .fold(f32::INFINITY, f32::min)
}

/// The leaf of surface `s` holding `q` (node `s` is the surface's root).
fn leaf_at(h: &Hierarchy, s: u32, q: Vec3) -> u32 {
    let n = h.surfaces[s as usize].normal;
    let mut node = s;
    while !h.nodes[node as usize].is_leaf() {
        node = h.nodes[node as usize]
            .children()
            .max_by(|&a, &b| {
                inside(&h.nodes[a as usize].polygon, n, q).total_cmp(&inside(
                    &h.nodes[b as usize].polygon,
                    n,
                    q,
                ))
            })
            .unwrap();
    }
    node
}

fn size_at(h: &Hierarchy, s: u32, q: Vec3) -> f32 {
    h.nodes[leaf_at(h, s, q) as usize].polygon.longest_edge()
}

/// Brute-force visibility between points, for checking the pass independently.
struct Vis {
    tris: Vec<Triangle>,
    bvh: Bvh,
}

impl Vis {
    fn new(t: &[[Vec3; 3]]) -> Vis {
        let tris: Vec<Triangle> = t.iter().map(|&t| Triangle::from_array(t)).collect();
        let b: Vec<Aabb> = tris.iter().map(|t| Aabb::new(t.v[0], t.v[1]).union_point(t.v[2])).collect();
        Vis { bvh: Bvh::build(&b), tris }
    }

    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let len = a.distance(b);
        let eps = 1e-4 * len + 1e-5;
        let ray =
            Ray { origin: a.into(), dir: ((b - a) / len).into(), t_min: eps, t_max: len - eps, time: 0.0 };
        let w = WatertightRay::new(&ray);
        !self.bvh.any_hit(&ray, |i, _| self.tris[i as usize].intersect_watertight(&w).is_some())
    }
}

fn lerp4(c: &[Vec3; 4], u: f32, v: f32) -> Vec3 {
    c[0].lerp(c[1], u).lerp(c[3].lerp(c[2], u), v)
}

#[test]
fn cornell_shadow_pass_makes_small_elements_along_the_box_shadows() {
    let (scene, input, h0) = cornell();
    let mut h = h0.clone();
    let t = Instant::now();
    let r = presubdivide_shadows(&mut h, &input, &ShadowSettings::new(MIN));
    eprintln!("cornell shadow pass: {r:?} in {:?}", t.elapsed());
    let d0 = Discrete::new(&h0);
    let d = Discrete::new(&h);
    assert_eq!(r.light_points, 4 + 16, "the light's corners and 16 stratified points");
    assert!(r.rays > 1000 && r.hits > 500 && r.leaves_split > 100, "{r:?}");
    assert_eq!((r.elements_before, r.elements_after), (d0.len(), d.len()));
    assert!(d.len() > 2 * d0.len());

    // Splitting tiles: the area is unchanged, surface by surface.
    let total = h0.total_area();
    let area: f64 = d.area.iter().map(|&a| a as f64).sum();
    assert!((area - total).abs() < 1e-5 * total, "{area} vs {total}");
    let mut per_surface = vec![0.0f64; input.surfaces.len()];
    for e in 0..d.len() {
        per_surface[h.nodes[d.elements[e] as usize].surface as usize] += d.area[e] as f64;
    }
    for (s, a) in per_surface.iter().enumerate() {
        let want = input.surfaces[s].polygon.area() as f64;
        assert!((a - want).abs() < 1e-5 * want.max(1e-3), "surface {s}: {a} vs {want}");
    }
    // No deeper than the minimum size allows: only nodes larger than it (or than the element
    // size, above the elements) were split, so no leaf is under half of it.
    for n in &h.nodes {
        if !n.is_leaf() {
            assert!(n.polygon.longest_edge() > MIN * 1.0001 || n.polygon.longest_edge() > SIZES.element);
        }
    }
    let smallest = d.polygon.iter().map(|p| p.longest_edge()).fold(f32::INFINITY, f32::min);
    assert!(smallest > MIN * 0.5 * 0.999, "{smallest}");
    assert!(smallest < MIN * 1.001, "some elements reach the minimum size: {smallest}");
    // Patches are untouched: the pass only splits below them.
    assert_eq!(h.patches, h0.patches);

    // The outline of the boxes' shadows as seen from the light's centre lies inside the
    // penumbrae: the floor there is split, almost everywhere to the minimum size. (The
    // contact lines where the boxes stand on the floor are not shadow edges of the scheme:
    // points next to the boxes are left out.)
    let floor = surfaces_named(&scene, &input, "floor")[0];
    let vis = Vis::new(&input.occluders);
    let centre = Vec3::new(0.0, 0.99, 0.01);
    let lit = |x: f32, z: f32| vis.visible(centre, Vec3::new(x, -1.0 + 1e-4, z));
    let near_box = |x: f32, z: f32| {
        (0..9).any(|k| {
            let o = Vec3::new((k % 3) as f32 - 1.0, 0.0, (k / 3) as f32 - 1.0) * 0.04;
            let p = Vec3::new(x, -1.0 + 1e-4, z) + o;
            !vis.visible(p, p + Vec3::Y * 0.1)
        })
    };
    let (mut outline, mut at_min) = (0, 0);
    let step = 0.01;
    for j in 0..195 {
        for i in 0..195 {
            let (x, z) = (-0.975 + i as f32 * step, -0.975 + j as f32 * step);
            let here = lit(x, z);
            if here == lit(x + step, z) && here == lit(x, z + step) || near_box(x, z) {
                continue;
            }
            outline += 1;
            let s = size_at(&h, floor, Vec3::new(x, -1.0, z));
            assert!(s <= 0.125 * 1.001, "the outline at ({x}, {z}) is in an unsplit element");
            at_min += (s <= MIN * 1.001) as usize;
        }
    }
    eprintln!("floor outline points from the light's centre: {outline}, {at_min} in minimum-size elements");
    assert!(outline > 200, "{outline}");
    assert!(at_min as f32 >= 0.9 * outline as f32, "{at_min} of {outline}");

    // Far from every outline, the original elements stay: the floor's front-left corner
    // (the element behind it is not: the tall box's front edge throws a penumbra to within
    // 0.03 of the red wall at z = 0.53, and the front-right corner is crossed by the small
    // box's shadow edge, which runs off the front of the floor near x = 0.8), the floor
    // under the small box, and the back wall's upper half (the tall box's shadow reaches
    // only its lower half).
    let back = surfaces_named(&scene, &input, "back")[0];
    for (s, q) in [
        (floor, Vec3::new(-0.9, -1.0, 0.9)),
        (floor, Vec3::new(-0.6, -1.0, 0.9)),
        (floor, Vec3::new(0.35, -1.0, 0.4)),
        (back, Vec3::new(-0.1, 0.6, -1.0)),
        (back, Vec3::new(0.1, 0.4, -1.0)),
        (back, Vec3::new(0.4, 0.9, -1.0)),
    ] {
        assert_eq!(size_at(&h, s, q), size_at(&h0, s, q), "surface {s} at {q} was split");
        assert!((size_at(&h, s, q) - SIZES.element).abs() < 1e-6);
    }
    let upper_back = (0..d.len())
        .filter(|&e| h.nodes[d.elements[e] as usize].surface == back && d.centre[e].y > 0.0)
        .all(|e| (d.polygon[e].longest_edge() - SIZES.element).abs() < 1e-6);
    assert!(upper_back, "the back wall's upper half has no shadow edge");
}

#[test]
fn cornell_shadow_pass_splits_where_and_only_where_the_light_is_partly_hidden() {
    // An independent check of every original element: brute-force visibility from a 9 x 9
    // grid on the light to a 7 x 7 grid on the element. If the set of visible light points
    // changes inside the element (its central 90%), a shadow boundary crosses it and it must
    // have been split; if the pass split it, a boundary must come within 10% of it.
    let (scene, input, h0) = cornell();
    let mut h = h0.clone();
    presubdivide_shadows(&mut h, &input, &ShadowSettings::new(MIN));
    let light = surfaces_named(&scene, &input, "light")[0];
    let lc = input.surfaces[light as usize].polygon.corners;
    let lights: Vec<Vec3> = (0..81).map(|k| lerp4(&lc, (k % 9) as f32 / 8.0, (k / 9) as f32 / 8.0)).collect();
    let vis = Vis::new(&input.occluders);
    let d0 = Discrete::new(&h0);
    let changes = |e: usize, grow: f32| {
        let c = d0.polygon[e].corners;
        let (mid, n) = (d0.centre[e], d0.normal[e]);
        let mut sets = std::collections::BTreeSet::new();
        for k in 0..49 {
            let q = lerp4(&c, (k % 7) as f32 / 6.0, (k / 7) as f32 / 6.0);
            let q = mid + (q - mid) * grow + n * 1e-4;
            // Points no light point can reach in any case are left out: above the light's
            // plane (its horizon is not a shadow), or where the tall box sinks into the floor.
            if q.y >= 0.99 || q.y <= -1.0 {
                continue;
            }
            let seen = lights
                .iter()
                .enumerate()
                .filter(|&(_, &l)| l.y > q.y && (l - q).dot(n) > 0.0 && vis.visible(l, q));
            sets.insert(seen.fold(0u128, |m, (i, _)| m | 1 << i));
        }
        sets.len() > 1
    };
    let (mut boundary, mut missed, mut spurious) = (0, 0, 0);
    for e in 0..d0.len() {
        if h0.nodes[d0.elements[e] as usize].surface == light {
            continue;
        }
        let split = !h.nodes[d0.elements[e] as usize].is_leaf();
        if changes(e, 0.9) {
            boundary += 1;
            missed += !split as usize;
        } else if split && !changes(e, 1.1) {
            spurious += 1;
        }
    }
    eprintln!(
        "{boundary} of {} elements cross a shadow boundary; missed {missed}, spurious {spurious}",
        d0.len()
    );
    assert!(boundary > 80, "{boundary}");
    assert_eq!((missed, spurious), (0, 0));
}

/// An emitting quad facing down at height `y` over the 2 x 2 floor, and optionally an
/// occluding square of half-size `r` at height `yo`.
fn light_over_floor(light_half: f32, y: f32, occluder: Option<(f32, f32)>) -> Scene {
    let mut s = builtin("cornell").unwrap();
    s.objects.clear();
    s.materials.clear();
    s.lights.clear();
    let quad = |c: [[f32; 3]; 4]| Shape::Polygon {
        vertices: c.iter().map(|&p| Vec3::from(p)).collect(),
        test: InsideTest::EdgeSide,
    };
    let white = s.add_material(Material::diffuse("white", Rgb::splat(0.7)));
    let lamp =
        s.add_material(Material { emission: Rgb::splat(5.0), ..Material::diffuse("lamp", Rgb::splat(0.5)) });
    let id = glam::Affine3A::IDENTITY;
    s.add_object("floor", quad([[-1., 0., 1.], [1., 0., 1.], [1., 0., -1.], [-1., 0., -1.]]), white, id);
    if light_half > 0.0 {
        let l = light_half;
        s.add_object("light", quad([[-l, y, -l], [l, y, -l], [l, y, l], [-l, y, l]]), lamp, id);
    }
    if let Some((r, yo)) = occluder {
        s.add_object("card", quad([[-r, yo, r], [r, yo, r], [r, yo, -r], [-r, yo, -r]]), white, id);
    }
    s
}

#[test]
fn a_light_over_a_floor_with_nothing_between_splits_nothing() {
    let scene = light_over_floor(0.2, 1.0, None);
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let mut h = Hierarchy::build(&scene, input.clone(), SIZES).unwrap();
    let before = h.nodes.len();
    let r = presubdivide_shadows(&mut h, &input, &ShadowSettings::new(MIN));
    eprintln!("light over floor: {r:?}");
    // Rays do go past the floor's and the light's open edges, but land nowhere.
    assert!(r.rays > 0, "{r:?}");
    assert_eq!((r.hits, r.leaves_split), (0, 0), "{r:?}");
    assert_eq!(r.elements_after, r.elements_before);
    assert_eq!(h.nodes.len(), before);
}

/// Runs the pass over a 0.5 x 0.5 card at height 0.5 above the floor, lit by `settings`'
/// lights only, whose sharp shadow is the rectangle `x0..x1` by `z0..z1` (chosen off the
/// element grid's lines). Leaves crossed by its outline must reach the minimum size, and
/// original elements it does not come near must stay whole.
fn check_sharp_outline(settings: ShadowSettings, [x0, x1, z0, z1]: [f32; 4]) {
    let scene = light_over_floor(0.0, 0.0, Some((0.25, 0.5)));
    let input = scene_surfaces(&scene, &Default::default()).unwrap();
    let h0 = Hierarchy::build(&scene, input.clone(), SIZES).unwrap();
    let mut h = h0.clone();
    let r = presubdivide_shadows(&mut h, &input, &settings);
    eprintln!("card: {r:?}");
    assert_eq!(r.light_points, 1);
    assert_eq!(r.edges, 4 + 4, "the floor's and the card's open edges (diagonals dropped)");
    assert!(r.hits > 0);
    let floor = 0;
    for k in 0..400 {
        let t = k as f32 / 399.0;
        let (x, z) = (x0 + (x1 - x0) * t, z0 + (z1 - z0) * t);
        for q in [Vec3::new(x, 0.0, z0), Vec3::new(x, 0.0, z1), Vec3::new(x0, 0.0, z), Vec3::new(x1, 0.0, z)]
        {
            let size = size_at(&h, floor, q);
            assert!(size <= MIN * 1.001, "outline at {q} in a leaf of {size}");
        }
    }
    let d0 = Discrete::new(&h0);
    let mut whole = 0;
    for e in 0..d0.len() {
        if h0.nodes[d0.elements[e] as usize].surface != floor {
            continue;
        }
        let v = d0.polygon[e].vertices();
        let (lo, hi) = v.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        // By a margin of rounding.
        let crosses = |c: f32, a: f32, b: f32| a - 1e-3 < c && c < b + 1e-3;
        let on_outline = (crosses(x0, lo.x, hi.x) || crosses(x1, lo.x, hi.x)) && lo.z < z1 && hi.z > z0
            || (crosses(z0, lo.z, hi.z) || crosses(z1, lo.z, hi.z)) && lo.x < x1 && hi.x > x0;
        if !on_outline {
            assert!(h.nodes[d0.elements[e] as usize].is_leaf(), "element at {} split", d0.centre[e]);
            whole += 1;
        }
    }
    assert!(whole > 40, "{whole}");
}

#[test]
fn a_point_light_over_a_card_outlines_its_sharp_shadow_exactly() {
    // From height 1.6 the card's shadow is a square of half-size 0.25 * 1.6 / 1.1.
    let half = 0.25 * 1.6 / 1.1;
    let settings =
        ShadowSettings { point_lights: vec![Vec3::new(0.0, 1.6, 0.0)], ..ShadowSettings::new(MIN) };
    check_sharp_outline(settings, [-half, half, -half, half]);
}

#[test]
fn a_directional_light_outlines_the_cards_shifted_shadow() {
    // Light travelling along (0.1, -1, 0.05) shifts the card's shadow by half that slope
    // times its height 0.5.
    let settings = ShadowSettings::new(MIN).with_lights(&[prism_scene::Light::Directional {
        direction: Vec3::new(0.1, -1.0, 0.05).normalize(),
        irradiance: Rgb::ONE,
    }]);
    assert_eq!(settings.directions.len(), 1);
    check_sharp_outline(settings, [-0.2, 0.3, -0.225, 0.275]);
}

#[test]
fn shadow_pass_is_deterministic_at_any_thread_count() {
    let (_, input, h0) = cornell();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut h = h0.clone();
        let r = pool.install(|| presubdivide_shadows(&mut h, &input, &ShadowSettings::new(MIN)));
        (r, h.nodes)
    };
    let (r1, n1) = run(1);
    let (r2, n2) = run(3);
    assert_eq!(r1, r2);
    assert!(n1 == n2, "node arrays differ");
    // Another seed moves the stratified samples, and with them the splits, a little.
    let mut h = h0.clone();
    let r3 = presubdivide_shadows(&mut h, &input, &ShadowSettings { seed: 7, ..ShadowSettings::new(MIN) });
    assert_ne!(r3.rays, r1.rays);
}

/// A made-up solution: on the floor (told by its normal and height), `hi` left of x = `at`
/// and `lo` right of it, by element centre; everywhere else a constant reflected 0.5.
fn floor_step(d: &Discrete, lo: f32, hi: f32, at: f32) -> Vec<Rgb> {
    (0..d.len())
        .map(|e| {
            if on_floor(d, e) {
                Rgb::splat(if d.centre[e].x < at { hi } else { lo })
            } else {
                d.emission[e] + Rgb::splat(0.5)
            }
        })
        .collect()
}

fn on_floor(d: &Discrete, e: usize) -> bool {
    d.normal[e].y > 0.999 && d.centre[e].y < -0.999
}

#[test]
fn gradient_refinement_splits_exactly_the_elements_along_a_step() {
    let (scene, input, mut h) = cornell();
    let floor = surfaces_named(&scene, &input, "floor")[0];
    let d = Discrete::new(&h);
    // Bright left half, dark right half: a contrast of 0.8 between the columns either side
    // of x = 0; everywhere else (other surfaces included) neighbours agree.
    let b = floor_step(&d, 0.2, 1.0, 0.0);
    let r = refine(&mut h, &d, &b, &RefineSettings::new(0.25, MIN));
    eprintln!("step: {r:?}");
    assert!((r.max_contrast - 0.8).abs() < 1e-5);
    let split: Vec<usize> = (0..d.len()).filter(|&e| !h.nodes[d.elements[e] as usize].is_leaf()).collect();
    let expected: Vec<usize> = (0..d.len())
        .filter(|&e| h.nodes[d.elements[e] as usize].surface == floor && d.centre[e].x.abs() < 0.25)
        .collect();
    assert_eq!(expected.len(), 16, "two columns of eight");
    assert_eq!(split, expected);
    assert_eq!((r.split, r.over_threshold, r.at_min_size), (16, 16, 0));
    assert_eq!(r.elements_after, Discrete::new(&h).len());
    assert_eq!(r.elements_after, d.len() + 16 * 3);

    // With a budget, only that many split (equal contrasts: the lowest indices).
    let (_, _, mut h) = cornell();
    let budget = RefineSettings { max_splits: Some(5), ..RefineSettings::new(0.25, MIN) };
    let r = refine(&mut h, &d, &b, &budget);
    assert_eq!((r.over_threshold, r.split), (16, 5));
    let split: Vec<usize> = (0..d.len()).filter(|&e| !h.nodes[d.elements[e] as usize].is_leaf()).collect();
    assert_eq!(split, expected[..5]);
}

#[test]
fn small_differences_in_the_dark_are_left_alone() {
    let (_, _, mut h) = cornell();
    let d = Discrete::new(&h);
    // A tenfold jump, but between values a thousandth of the scene's mean.
    let b = floor_step(&d, 5e-5, 5e-4, 0.0);
    let r = refine(&mut h, &d, &b, &RefineSettings::new(0.25, MIN));
    assert_eq!((r.over_threshold, r.split), (0, 0), "{r:?}");
    // Without the floor it would refine.
    let r = refine(&mut h, &d, &b, &RefineSettings { floor: 0.0, ..RefineSettings::new(0.25, MIN) });
    assert_eq!(r.split, 16, "{r:?}");
}

#[test]
fn neighbours_are_found_across_t_junctions() {
    let (scene, input, mut h) = cornell();
    let floor = surfaces_named(&scene, &input, "floor")[0];
    // Split one floor element (0.25 across) into four: its neighbours now meet two small
    // elements each along one edge.
    let d = Discrete::new(&h);
    let big = (0..d.len())
        .find(|&e| {
            h.nodes[d.elements[e] as usize].surface == floor
                && d.centre[e].distance(Vec3::new(0.125, -1.0, 0.125)) < 1e-4
        })
        .unwrap();
    h.subdivide(d.elements[big]);
    let d = Discrete::new(&h);
    let nb = Neighbours::of_discrete(&d);
    let find = |c: Vec3| (0..d.len()).find(|&e| d.centre[e].distance(c) < 1e-4).unwrap();
    let right = find(Vec3::new(0.375, -1.0, 0.125));
    let small_right = [find(Vec3::new(0.1875, -1.0, 0.0625)), find(Vec3::new(0.1875, -1.0, 0.1875))];
    let small_left = find(Vec3::new(0.0625, -1.0, 0.0625));
    let mut got: Vec<u32> = nb.of(right).to_vec();
    got.sort();
    // The right neighbour sees the two small elements on its left, its own right, front and
    // back neighbours, and nothing on the walls.
    assert_eq!(got.len(), 5, "{got:?}");
    for s in small_right {
        let k = nb.of(right).iter().position(|&f| f as usize == s).expect("T-junction neighbour");
        assert!((nb.shared(right)[k] - 0.125).abs() < 1e-5);
        assert!(nb.of(s).contains(&(right as u32)));
    }
    let shared_total: f32 = nb.shared(right).iter().sum();
    assert!((shared_total - 4.0 * 0.25).abs() < 1e-4, "{shared_total}");
    assert!(!nb.of(right).contains(&(small_left as u32)));
    // Every floor element of the 8 x 8 grid (plus the 4 small ones) has 2 to 5 neighbours,
    // all on the floor; the pairs are symmetric.
    for e in 0..d.len() {
        for &f in nb.of(e) {
            assert!(nb.of(f as usize).contains(&(e as u32)));
            assert_eq!(
                h.nodes[d.elements[f as usize] as usize].surface,
                h.nodes[d.elements[e] as usize].surface
            );
        }
    }

    // The four small elements are bright, all else dim: the small ones split (0.125 is
    // over the minimum size), and so do the four big elements sharing an edge with them,
    // two of which meet them across T-junctions; the diagonal ones share only a corner.
    let mut b: Vec<Rgb> = (0..d.len()).map(|e| d.emission[e] + Rgb::splat(0.5)).collect();
    let small: Vec<usize> = (0..4)
        .map(|k| find(Vec3::new(0.0625 + 0.125 * (k % 2) as f32, -1.0, 0.0625 + 0.125 * (k / 2) as f32)))
        .collect();
    for &s in &small {
        b[s] = Rgb::splat(2.0);
    }
    let r = refine(&mut h, &d, &b, &RefineSettings::new(0.25, 0.1));
    let mut expected: Vec<usize> = small.clone();
    for c in [(0.375, 0.125), (-0.125, 0.125), (0.125, 0.375), (0.125, -0.125)] {
        expected.push(find(Vec3::new(c.0, -1.0, c.1)));
    }
    expected.sort();
    let split: Vec<usize> = (0..d.len()).filter(|&e| !h.nodes[d.elements[e] as usize].is_leaf()).collect();
    assert_eq!(split, expected, "{r:?}");
    assert_eq!(r.split, 8);
}

#[test]
fn adapting_a_step_converges_to_the_minimum_size_along_it() {
    // A "solver" that samples a fixed step function at element centres: refinement must
    // close in on the step, reach the minimum size there, and stop.
    let (scene, input, mut h) = cornell();
    let floor = surfaces_named(&scene, &input, "floor")[0];
    let before = Discrete::new(&h).len();
    let step = 0.3;
    let solved = adapt(&mut h, &RefineSettings::new(0.25, MIN), 10, |d: &Discrete| {
        Ok::<_, ()>(floor_step(d, 0.2, 1.0, step))
    });
    let a = solved.unwrap();
    eprintln!("adapt rounds: {:?}", a.rounds.iter().map(|r| (r.split, r.elements_after)).collect::<Vec<_>>());
    assert!(a.rounds.len() >= 3 && a.rounds.len() < 10, "{}", a.rounds.len());
    assert_eq!(a.rounds.last().unwrap().split, 0);
    assert!(a.rounds.last().unwrap().at_min_size > 0);
    assert_eq!(a.discrete.len(), a.radiosity.len());
    assert!(a.discrete.len() > before);
    // Elements touching x = 0.3 are at the minimum size; away from it (> 0.25) unchanged.
    let d = &a.discrete;
    for e in 0..d.len() {
        if h.nodes[d.elements[e] as usize].surface != floor {
            continue;
        }
        let (lo, hi) = d.polygon[e]
            .vertices()
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| (a.min(v.x), b.max(v.x)));
        let size = d.polygon[e].longest_edge();
        if lo < step && hi > step {
            assert!(size <= MIN * 1.001, "element {lo}..{hi} straddles the step at size {size}");
        }
        if lo > step + 0.25 || hi < step - 0.25 {
            assert!((size - SIZES.element).abs() < 1e-6, "element {lo}..{hi} refined at size {size}");
        }
    }
}

#[test]
fn element_sizes_for_benchmark_counts() {
    let (scene, input, _) = cornell();
    for target in [1_000, 10_000, 100_000] {
        let t = Instant::now();
        let size = element_size_for(target, &input.surfaces, 0.5);
        let sizes = Sizes { patch: 0.5, element: size };
        let n = element_count(&input.surfaces, sizes);
        let found = t.elapsed();
        let built = Discrete::new(&Hierarchy::build(&scene, input.clone(), sizes).unwrap()).len();
        eprintln!("target {target}: element size {size} gives {n} elements (found in {found:?})");
        assert_eq!(n, built);
        assert!((n as f64 / target as f64 - 1.0).abs() < 0.15, "{target}: {n}");
    }
}
