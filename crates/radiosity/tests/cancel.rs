//! The set-up of a scene solve stops when its flag is raised, before the first shot that
//! the progress callback could stop: a raised flag gives no solution and no shot, a lowered
//! one the plain solve's solution, and one raised along the shots stops them.

use prism_radiosity::Sizes;
use prism_radiosity::pipeline::{Settings, quiet, solve_scene, solve_scene_until};
use prism_radiosity::solve::Progress;
use prism_scene::builtin::builtin;
use std::sync::atomic::{AtomicBool, Ordering};

fn settings() -> Settings {
    Settings { sizes: Some(Sizes { patch: 0.5, element: 0.25 }), ..Default::default() }
}

#[test]
fn a_raised_flag_stops_the_set_up_and_a_lowered_one_changes_nothing() {
    let scene = builtin("cornell").expect("the Cornell box");
    let want = solve_scene(&scene, &settings(), &mut quiet).expect("solved");
    let lowered = AtomicBool::new(false);
    let got = solve_scene_until(&scene, &settings(), &mut quiet, Some(&lowered)).expect("solved");
    let got = got.expect("a lowered flag stopped the solve");
    assert_eq!(got.solution.radiosity, want.solution.radiosity, "a lowered flag changed the solution");
    assert_eq!(got.solution.stats.iterations, want.solution.stats.iterations);

    let raised = AtomicBool::new(true);
    let mut shots = 0;
    let mut count = |_: Progress, _: &prism_radiosity::Hierarchy| {
        shots += 1;
        true
    };
    let got = solve_scene_until(&scene, &settings(), &mut count, Some(&raised)).expect("no error");
    assert!(got.is_none(), "a raised flag still solved");
    assert_eq!(shots, 0, "a raised flag still shot");

    // Raised along the solve: the shots stop at the next one.
    let flag = AtomicBool::new(false);
    let mut shots = 0;
    let mut raise_at_3 = |_: Progress, _: &prism_radiosity::Hierarchy| {
        shots += 1;
        if shots == 3 {
            flag.store(true, Ordering::SeqCst);
        }
        true
    };
    let got = solve_scene_until(&scene, &settings(), &mut raise_at_3, Some(&flag)).expect("no error");
    let got = got.expect("stopped after the first shot: the solution so far");
    assert!(got.solution.stats.interrupted, "the solve ran on");
    assert!(want.solution.stats.iterations > 5, "{} shots: too few to tell", want.solution.stats.iterations);
    assert!(got.solution.stats.iterations <= 4, "{} shots after the flag", got.solution.stats.iterations);
}
