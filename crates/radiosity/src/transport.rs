//! Form factors between the discretisation's elements and patches, by any of the three
//! methods of [`crate::formfactor`], in the two shapes the solvers need: a **row** (what one
//! element receives from every patch: the matrix solution gathers) and a **column** (what
//! every element receives from one patch: progressive refinement shoots).
//!
//! Form factors here are receiver-centric: `F[e][p]` is the fraction of the energy leaving
//! element `e` that reaches patch `p`, so `e` gathers `rho_e F[e][p] B_p`. The hemicube
//! computes the other way round at the shooter and converts by reciprocity,
//! `A_e F[e][p] = A_p F[p][e]`.

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{RadiosityError, Result};
use crate::formfactor::raycast::{self, Visibility};
use crate::formfactor::{FormFactorMethod, Hemicube, HemicubeScratch, MixedPolygons, analytic};
use crate::hierarchy::Discrete;
use crate::surface::SceneSurfaces;

/// How form factors are computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormFactorSettings {
    pub method: FormFactorMethod,
    /// Pixels along a side of the hemicube's top face.
    pub hemicube_res: usize,
    /// Shadow rays per form factor (analytic: to points on the source; ray casting: the
    /// source sample points, each a shadow ray).
    pub samples: u32,
}

impl Default for FormFactorSettings {
    fn default() -> Self {
        FormFactorSettings { method: FormFactorMethod::Analytic, hemicube_res: 128, samples: 4 }
    }
}

impl FormFactorSettings {
    pub fn check(&self) -> Result<()> {
        if self.method == FormFactorMethod::Hemicube && !(2..=8192).contains(&self.hemicube_res) {
            return Err(RadiosityError::Settings(format!(
                "hemicube resolution {} must be between 2 and 8192",
                self.hemicube_res
            )));
        }
        if self.method != FormFactorMethod::Hemicube && !(1..=65536).contains(&self.samples) {
            return Err(RadiosityError::Settings(format!(
                "{} form factors need 1 to 65536 samples, not {}",
                self.method, self.samples
            )));
        }
        Ok(())
    }
}

/// Form factors over one discretisation, with the occluders of its scene.
pub struct Transport {
    pub settings: FormFactorSettings,
    vis: Visibility,
    hemicube: Option<Hemicube>,
    /// Transparent occluders: they block the hemicube's view without being patches.
    extra: Vec<[Vec3; 3]>,
}

impl Transport {
    pub fn new(input: &SceneSurfaces, settings: FormFactorSettings) -> Result<Transport> {
        settings.check()?;
        let vis = Visibility::new(input.occluders.clone());
        let hemicube =
            (settings.method == FormFactorMethod::Hemicube).then(|| Hemicube::new(settings.hemicube_res));
        let extra = input
            .occluders
            .iter()
            .zip(&input.occluder_surface)
            .filter(|(_, s)| **s == crate::hierarchy::NONE)
            .map(|(t, _)| *t)
            .collect();
        Ok(Transport { settings, vis, hemicube, extra })
    }

    pub fn visibility(&self) -> &Visibility {
        &self.vis
    }

    /// Form factor from the point `p` (normal `n`) to the polygon `src`, occlusion included;
    /// `seed` decorrelates ray-cast samples between calls.
    #[inline]
    pub fn point_to_polygon(&self, p: Vec3, n: Vec3, src: &[Vec3], seed: u64) -> f32 {
        let s = self.settings.samples;
        let f = match self.settings.method {
            FormFactorMethod::RayCast => raycast::point_to_polygon(p, n, src, s, seed, &self.vis),
            _ => raycast::analytic_visible(p, n, src, &self.vis, s),
        };
        f as f32
    }

    /// The unoccluded point-to-polygon form factor (exact).
    #[inline]
    pub fn unoccluded(p: Vec3, n: Vec3, src: &[Vec3]) -> f32 {
        analytic::point_to_polygon(p, n, src) as f32
    }

    /// `out[e * patches + p]` = F from element `e` to patch `p`, for all pairs (the rows of
    /// the matrix), in parallel over elements.
    pub fn matrix(&self, d: &Discrete, out: &mut [f32]) {
        let np = d.patch_count();
        let patch_polys = patch_polygons(d);
        match &self.hemicube {
            Some(hc) => {
                let polys = self.hemicube_polygons(&patch_polys);
                out.par_chunks_mut(np).enumerate().for_each_init(
                    || (HemicubeScratch::default(), vec![0.0f32; polys.len()]),
                    |(scratch, row), (e, out_row)| {
                        hc.form_factors(scratch, d.centre[e], d.normal[e], &polys.view(), row);
                        out_row.copy_from_slice(&row[..np]);
                        // A patch cannot see its own elements (they are coplanar).
                        out_row[d.patch_of[e] as usize] = 0.0;
                    },
                );
            }
            None => {
                out.par_chunks_mut(np).enumerate().for_each(|(e, row)| {
                    let own = d.patch_of[e] as usize;
                    for (p, f) in row.iter_mut().enumerate() {
                        *f = if p == own {
                            0.0
                        } else {
                            self.point_to_polygon(
                                d.centre[e],
                                d.normal[e],
                                &patch_polys[p].0[..patch_polys[p].1],
                                pair_seed(e, p),
                            )
                        };
                    }
                });
            }
        }
    }

    /// `out[e]` = F from element `e` to patch `p` for every element (what each receives
    /// when `p` shoots), in parallel over elements.
    pub fn column(&self, d: &Discrete, p: usize, scratch: &mut ColumnScratch, out: &mut [f32]) {
        let src = &d.patch_polygon(p);
        match &self.hemicube {
            Some(hc) => {
                let polys =
                    scratch.element_polys.get_or_insert_with(|| self.hemicube_polygons(&element_polygons(d)));
                let hs = scratch.hemicube.get_or_insert_with(HemicubeScratch::default);
                scratch.row.resize(polys.len(), 0.0);
                let (c, n) = (d.patch_centre(p), d.patch_normal(p));
                hc.form_factors(hs, c, n, &polys.view(), &mut scratch.row);
                let ap = d.patch_area(p);
                let own = d.patch_elements(p);
                out.iter_mut().enumerate().for_each(|(e, f)| {
                    *f = if own.contains(&e) { 0.0 } else { scratch.row[e] * ap / d.area[e] };
                });
            }
            None => {
                let own = d.patch_elements(p);
                let pn = d.patch_normal(p);
                out.par_iter_mut().enumerate().for_each(|(e, f)| {
                    // Cheap rejections first: coplanar, or facing away from each other.
                    *f = if own.contains(&e) || (d.centre[e] - src.0[0]).dot(pn) <= 0.0 {
                        0.0
                    } else {
                        self.point_to_polygon(d.centre[e], d.normal[e], &src.0[..src.1], pair_seed(e, p))
                    };
                });
            }
        }
    }

    fn hemicube_polygons(&self, polys: &[([Vec3; 4], usize)]) -> HemicubeInput {
        let mut input = HemicubeInput::default();
        for (p, n) in polys {
            input.corners.push(*p);
            input.counts.push(*n as u8);
        }
        for t in &self.extra {
            input.corners.push([t[0], t[1], t[2], t[2]]);
            input.counts.push(3);
        }
        input
    }
}

/// Reused between shots.
#[derive(Default)]
pub struct ColumnScratch {
    element_polys: Option<HemicubeInput>,
    hemicube: Option<HemicubeScratch>,
    row: Vec<f32>,
}

/// Polygons in the hemicube's input layout.
#[derive(Default)]
struct HemicubeInput {
    corners: Vec<[Vec3; 4]>,
    counts: Vec<u8>,
}

impl HemicubeInput {
    fn len(&self) -> usize {
        self.counts.len()
    }

    fn view(&self) -> MixedPolygons<'_> {
        MixedPolygons { vertices: &self.corners, counts: &self.counts }
    }
}

fn patch_polygons(d: &Discrete) -> Vec<([Vec3; 4], usize)> {
    (0..d.patch_count()).map(|p| d.patch_polygon(p)).collect()
}

fn element_polygons(d: &Discrete) -> Vec<([Vec3; 4], usize)> {
    d.polygon.iter().map(|p| (p.corners, p.count as usize)).collect()
}

/// A seed per (receiver, source) pair, so ray-cast samples do not depend on the order of
/// work (and thus not on the thread count).
#[inline]
pub fn pair_seed(e: usize, p: usize) -> u64 {
    let mut x = (e as u64) << 32 ^ p as u64 ^ 0x9e37_79b9_7f4a_7c15;
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}
