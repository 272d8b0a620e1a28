//! `prism.radiosity.solve`: the radiosity pipeline of `prism radiosity` on a scene, giving
//! the solved, coloured mesh as arrays and the energy bookkeeping as a dict. Ctrl-C stops
//! the solver (KeyboardInterrupt), as it stops the command line's.

use crate::errors::{to_py, value_error};
use crate::scene::PyScene;
use numpy::PyArray1;
use prism_core::color::luminance;
use prism_radiosity::Sizes;
use prism_radiosity::formfactor::FormFactorMethod;
use prism_radiosity::output::coloured_mesh;
use prism_radiosity::pipeline::{Adaptive, Settings, solve_scene};
use prism_radiosity::solve::{Method, SolveSettings};
use prism_radiosity::transport::FormFactorSettings;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::Ordering;

fn rgb_list(c: prism_core::Rgb) -> Vec<f32> {
    c.to_array().to_vec()
}

/// Solves `scene` by radiosity; see the docstring of `prism.radiosity.solve`.
#[pyfunction]
#[pyo3(signature = (scene, method="progressive", form_factor="analytic", patch_size=None, element_size=None, fraction=0.99, max_shots=10000, tolerance=1e-4, f_eps=0.02, hemicube_res=128, ff_samples=4, ambient=false, refine=0, shadow_subdivision=false))]
#[allow(clippy::too_many_arguments)]
pub fn radiosity_solve<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyScene>,
    method: &str,
    form_factor: &str,
    patch_size: Option<f32>,
    element_size: Option<f32>,
    fraction: f32,
    max_shots: usize,
    tolerance: f32,
    f_eps: f32,
    hemicube_res: usize,
    ff_samples: u32,
    ambient: bool,
    refine: usize,
    shadow_subdivision: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let method: Method = method.parse().map_err(value_error)?;
    let ff: FormFactorMethod = form_factor.parse().map_err(|e| value_error(format!("form_factor: {e}")))?;
    let pos = |x: f32| x.is_finite() && x > 0.0;
    if !(fraction > 0.0 && fraction < 1.0) {
        return Err(value_error(format!("fraction {fraction}: must be between 0 and 1")));
    }
    if !pos(tolerance) || !pos(f_eps) {
        return Err(value_error("tolerance and f_eps must be positive numbers"));
    }
    if !(1..=4096).contains(&ff_samples) {
        return Err(value_error(format!("ff_samples {ff_samples}: must be between 1 and 4096")));
    }
    if max_shots == 0 {
        return Err(value_error("max_shots: must be at least 1"));
    }
    if refine > 20 {
        return Err(value_error(format!("refine {refine}: at most 20 rounds")));
    }
    let sizes = match (patch_size, element_size) {
        (None, None) => None,
        (p, e) => {
            let patch = p.or(e.map(|e| 4.0 * e)).unwrap_or(1.0);
            let element = e.unwrap_or(patch / 4.0);
            if !pos(patch) || !pos(element) {
                return Err(value_error("patch_size and element_size must be positive numbers"));
            }
            Some(Sizes { patch, element })
        }
    };
    let settings = Settings {
        sizes,
        form_factors: FormFactorSettings { method: ff, hemicube_res, samples: ff_samples },
        solve: SolveSettings {
            method,
            tolerance,
            shoot_fraction: fraction,
            max_shots,
            ambient,
            f_eps,
            ..Default::default()
        },
        adaptive: Adaptive { shadows: shadow_subdivision, rounds: refine, threshold: 0.25, min_size: 0.0 },
        ..Default::default()
    };
    let s = scene.borrow().scene.clone();
    let s = &s;
    let settings = &settings;
    let solved = crate::interrupt::run(py, |cancel| {
        let mut progress = |_: prism_radiosity::solve::Progress, _: &prism_radiosity::Hierarchy| {
            !cancel.load(Ordering::SeqCst)
        };
        solve_scene(s, settings, &mut progress).map(|solved| {
            let cm = coloured_mesh(&solved.hierarchy, &solved.solution.discrete, &solved.solution.radiosity);
            (solved.solution.energy, solved.solution.stats, solved.sizes, cm)
        })
    })?
    .map_err(to_py)?;
    let (energy, stats, sizes, cm) = solved;
    let out = crate::mesh::mesh_dict(py, &cm.mesh, vec![], vec![])?;
    // (`colors` of the coloured mesh are vertex radiances B / pi, linear.)
    out.set_item("radiance", out.get_item("colors")?)?;
    out.set_item("radiosity", crate::arrays::vec3_array(py, &cm.radiosity)?)?;
    out.set_item("element", PyArray1::from_slice(py, &cm.element))?;
    out.set_item("surface", PyArray1::from_slice(py, &cm.surface))?;
    let e = PyDict::new(py);
    e.set_item("emitted", rgb_list(energy.emitted))?;
    e.set_item("absorbed", rgb_list(energy.absorbed))?;
    e.set_item("unshot", rgb_list(energy.unshot))?;
    e.set_item("lost", rgb_list(energy.lost))?;
    e.set_item("emitted_luminance", luminance(energy.emitted))?;
    let [a, u, l] = energy.shares();
    e.set_item("absorbed_share", a)?;
    e.set_item("unshot_share", u)?;
    e.set_item("lost_share", l)?;
    out.set_item("energy", e)?;
    let st = PyDict::new(py);
    st.set_item("elements", stats.elements)?;
    st.set_item("patches", stats.patches)?;
    st.set_item("form_factors", stats.form_factors)?;
    st.set_item("form_factor_ms", stats.form_factor_ms)?;
    st.set_item("solve_ms", stats.solve_ms)?;
    st.set_item("iterations", stats.iterations)?;
    st.set_item("residual", stats.residual)?;
    st.set_item("links", stats.links)?;
    st.set_item("interrupted", stats.interrupted)?;
    st.set_item("patch_size", sizes.patch)?;
    st.set_item("element_size", sizes.element)?;
    st.set_item("method", method.name())?;
    out.set_item("stats", st)?;
    Ok(out)
}
