//! `glossy figures`: the paper's plots (figures 5, 6 and a figure-7 diagram) and the plane-fit error
//! against the plane count, as PNG charts with their data as CSV, all computed by `glossy-optics`.
//!
//! - `fig5-blur-radius`: relative filter radius `r/d` against distance for object heights 0.5 to 2.5 m,
//!   eye 1.65 m (`relative_blur_radius`), at `--alpha-deg` (the paper's text: 5 degrees).
//! - `fig6-fresnel`: Fresnel factor against distance for the same heights, eta `--ior` (paper: 1.5).
//! - `fig7-planes`: side view of the attenuation planes fitted for the chosen view (its eye height
//!   above the floor, `--planes`, `--orientation`, `--alpha-deg`, `--ior`, `--fade-rate`,
//!   `--fresnel`): floor, eye, and each plane as its folded line below the floor.
//! - `fit-error`: RMS and maximum error of the plane fit against the exact `A(d, h)` (`fit_error`)
//!   for 1 to 1024 planes, tilted (with the chosen Fresnel setting) and parallel (Fresnel off, as
//!   in figure 13), at the view's eye height.

use crate::args::FiguresArgs;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glossy_optics::{
    fit_error, fit_planes, fresnel_dielectric, incidence_cos, relative_blur_radius, OpticsParams,
    PlaneFit, PlaneOrientation, FOLD_HEIGHT_M, MAX_PLANES,
};
use glossy_plot::{line_chart_png, write_csv, Axis, Chart, LegendPosition, Series};
use glossy_reflect::Attenuation;
use std::path::Path;

/// Eye height of figures 5 and 6, metres.
const PAPER_EYE_HEIGHT_M: f64 = 1.65;
/// Object heights of figures 5 and 6, metres ("0.5 to 2.5 m in 0.5 m steps").
const PAPER_HEIGHTS_M: [f64; 5] = [0.5, 1.0, 1.5, 2.0, 2.5];
/// Distance range of figures 5 and 6, metres; the paper's claim "constant from about 5 m" needs
/// several times that to be seen.
const PAPER_DISTANCE_M: (f64, f64) = (0.25, 20.0);
/// Samples per curve.
const CURVE_SAMPLES: usize = 400;
/// Chart size in pixels.
const CHART_SIZE: (u32, u32) = (960, 640);

/// Runs `glossy figures`.
pub fn run(args: &FiguresArgs) -> Result<()> {
    let options = scene_args::options(&args.scene);
    options.validate()?;
    let settings = options.paper;
    let scene = scene_args::load_scene(&args.scene)?;
    let view = scene_args::view(&args.scene, &scene)?;
    let plane = glossy_renderer::reflector_plane(&scene)
        .context("the scene has no reflecting floor to draw planes for")?;
    let eye_height_m = f64::from(plane.height_of(view.eye));
    if eye_height_m.is_nan() || eye_height_m <= 0.0 {
        bail!(
            "the eye of view `{}` is {eye_height_m:.3} m above the floor; it must be above it",
            view.name
        );
    }
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create `{}`", args.out_dir.display()))?;
    let out = args.out_dir.as_path();

    // The paper's figures 5 and 6 are for its own eye height; the view's is used for 7 and the error.
    let paper = OpticsParams {
        eye_height_m: PAPER_EYE_HEIGHT_M,
        ..settings.optics(PAPER_EYE_HEIGHT_M as f32)?
    };
    let params = settings.optics(eye_height_m as f32)?;
    let (count, orientation) = match settings.attenuation {
        Attenuation::Planes { count, orientation } => (count, orientation),
        // The diagram needs planes; --attenuation off/analytic still get the default set drawn.
        _ => (args.scene.planes, PlaneOrientation::Tilted),
    };

    let fig5 = blur_radius_series(&paper);
    write_figure(
        out,
        "fig5-blur-radius",
        &Chart::new(
            format!(
                "Fig. 5: relative filter radius r/d (eye {} m, alpha {}°)",
                paper.eye_height_m, paper.alpha_deg
            ),
            Axis::linear("distance d (m)"),
            Axis::linear("r/d"),
        )
        .with_legend(LegendPosition::UpperRight),
        "d_m",
        "r_over_d",
        &fig5,
    )?;
    let fig6 = fresnel_series(&paper);
    write_figure(
        out,
        "fig6-fresnel",
        &Chart::new(
            format!(
                "Fig. 6: Fresnel factor F (eye {} m, eta {})",
                paper.eye_height_m, paper.ior
            ),
            Axis::linear("distance d (m)"),
            Axis::linear("F").with_range(0.0, 1.0),
        )
        .with_legend(LegendPosition::UpperLeft),
        "d_m",
        "fresnel",
        &fig6,
    )?;

    let fit = fit_planes(&params, count, &settings.fit_domain, orientation)?;
    let fig7 = planes_diagram_series(&fit);
    let d_max = fit.domain.d_max_m;
    let (lo, hi) = diagram_height_range(&fit);
    write_figure(
        out,
        "fig7-planes",
        &Chart::new(
            format!(
                "Fig. 7: {count} {} attenuation planes, view `{}` (eye {:.2} m)",
                orientation_name(orientation),
                view.name,
                eye_height_m
            ),
            Axis::linear("distance along the view d (m)").with_range(0.0, d_max),
            Axis::linear("height above the floor (m); planes below it").with_range(lo, hi),
        )
        .with_legend(LegendPosition::LowerLeft),
        "d_m",
        "height_m",
        &fig7,
    )?;

    let errors = fit_error_series(&params, &settings.fit_domain)?;
    write_figure(
        out,
        "fit-error",
        &Chart::new(
            format!("Plane-fit error against exact A(d, h), eye {eye_height_m:.2} m"),
            Axis::log("attenuation planes N"),
            Axis::log("error in A"),
        )
        .with_legend(LegendPosition::UpperRight),
        "planes",
        "error",
        &errors,
    )?;
    eprintln!(
        "wrote fig5-blur-radius, fig6-fresnel, fig7-planes, fit-error (.png, .csv) to {}",
        out.display()
    );
    Ok(())
}

/// Writes `DIR/NAME.png` and `DIR/NAME.csv`.
fn write_figure(
    out: &Path,
    name: &str,
    chart: &Chart,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    let chart = chart.clone().with_size(CHART_SIZE.0, CHART_SIZE.1);
    line_chart_png(&out.join(format!("{name}.png")), &chart, series)?;
    write_csv(&out.join(format!("{name}.csv")), x_label, y_label, series)?;
    Ok(())
}

fn orientation_name(o: PlaneOrientation) -> &'static str {
    match o {
        PlaneOrientation::Tilted => "tilted",
        PlaneOrientation::Parallel => "parallel",
    }
}

/// Distances of figures 5 and 6, evenly spaced.
fn paper_distances() -> impl Iterator<Item = f64> {
    let (a, b) = PAPER_DISTANCE_M;
    (0..CURVE_SAMPLES).map(move |i| a + (b - a) * i as f64 / (CURVE_SAMPLES - 1) as f64)
}

/// Figure 5: `r/d` against `d`, one series per object height.
pub fn blur_radius_series(p: &OpticsParams) -> Vec<Series> {
    PAPER_HEIGHTS_M
        .iter()
        .map(|&h| {
            Series::new(
                format!("h = {h} m"),
                paper_distances()
                    .map(|d| (d, relative_blur_radius(d, h, p.eye_height_m, p.alpha_rad()))),
            )
        })
        .collect()
}

/// Figure 6: the Fresnel factor against `d`, one series per object height.
pub fn fresnel_series(p: &OpticsParams) -> Vec<Series> {
    PAPER_HEIGHTS_M
        .iter()
        .map(|&h| {
            Series::new(
                format!("h = {h} m"),
                paper_distances().map(|d| {
                    (
                        d,
                        fresnel_dielectric(incidence_cos(d, h, p.eye_height_m), p.ior),
                    )
                }),
            )
        })
        .collect()
}

/// Figure 7 as a side view: the floor, the eye, and every plane's folded surface, drawn at
/// `-depth` (the mirrored scene lies below the floor).
pub fn planes_diagram_series(fit: &PlaneFit) -> Vec<Series> {
    let d_max = fit.domain.d_max_m;
    let e = fit.params.eye_height_m;
    let mut series = vec![
        Series::new("floor (reflector)", [(0.0, 0.0), (d_max, 0.0)]),
        Series::new("eye", [(0.0, e)]),
    ];
    let count = fit.planes.len();
    for (i, plane) in fit.planes.iter().enumerate() {
        // The fold is a kink: sample it exactly, plus the ends.
        let mut ds = vec![0.0, d_max];
        if plane.slope != 0.0 {
            let kink = (FOLD_HEIGHT_M - plane.height_m) / plane.slope;
            if kink > 0.0 && kink < d_max {
                ds.insert(1, kink);
            }
        }
        let name = if i == 0 {
            format!("attenuation planes ({count}), mirrored side")
        } else {
            String::new()
        };
        series.push(Series::new(
            name,
            ds.into_iter().map(|d| (d, -plane.surface_height_m(d))),
        ));
    }
    // The eye ray to the mirror image of the deepest point at the far end, for scale.
    series.push(Series::new(
        "eye ray to a mirror image",
        [(0.0, e), (d_max, -fit.domain.h_max_m)],
    ));
    series
}

/// Vertical extent of the diagram: the eye above, the deepest plane (or the domain) below.
fn diagram_height_range(fit: &PlaneFit) -> (f64, f64) {
    let d_max = fit.domain.d_max_m;
    let deepest = fit
        .planes
        .iter()
        .map(|p| p.surface_height_m(d_max))
        .fold(fit.domain.h_max_m, f64::max);
    (-deepest * 1.05, fit.params.eye_height_m * 1.6)
}

/// Plane counts of the error chart: powers of two up to [`MAX_PLANES`].
fn error_counts() -> impl Iterator<Item = u32> {
    (0..=MAX_PLANES.ilog2()).map(|k| 1u32 << k)
}

/// RMS and maximum plane-fit error against `N`, tilted (with `p`'s Fresnel setting) and parallel
/// (Fresnel off, figure 13).
pub fn fit_error_series(
    p: &OpticsParams,
    domain: &glossy_optics::FitDomain,
) -> Result<Vec<Series>> {
    let parallel = p.with_fresnel(false);
    let cases = [
        ("tilted", *p, PlaneOrientation::Tilted),
        ("parallel, no Fresnel", parallel, PlaneOrientation::Parallel),
    ];
    let mut series = Vec::new();
    for (name, params, orientation) in cases {
        let mut rms = Vec::new();
        let mut max = Vec::new();
        for n in error_counts() {
            let fit = fit_planes(&params, n, domain, orientation)?;
            let err = fit_error(&fit);
            // A log axis cannot show an exact zero; the fit is never exact, but guard anyway.
            rms.push((f64::from(n), err.rms.max(1e-9)));
            max.push((f64::from(n), err.max.max(1e-9)));
        }
        series.push(Series::new(format!("RMS, {name}"), rms));
        series.push(Series::new(format!("max, {name}"), max));
    }
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glossy_optics::FitDomain;

    #[test]
    fn fig5_tends_to_the_paper_asymptote_and_orders_by_height() {
        let p = OpticsParams::default();
        let s = blur_radius_series(&p);
        assert_eq!(s.len(), 5);
        // Far away r/d -> tan(alpha) h / (e + h), the "approximately constant" radius.
        for (series, h) in s.iter().zip(PAPER_HEIGHTS_M) {
            let (d, r) = *series.points.last().unwrap();
            assert_eq!(d, 20.0);
            let limit = p.alpha_rad().tan() * h / (p.eye_height_m + h);
            assert!((r - limit).abs() / limit < 0.05, "h {h}: {r} vs {limit}");
        }
        // Taller objects need larger radii at every distance (bottom to top, as in the caption).
        for pair in s.windows(2) {
            for (a, b) in pair[0].points.iter().zip(&pair[1].points) {
                assert!(b.1 > a.1);
            }
        }
    }

    #[test]
    fn fig6_rises_with_distance_and_falls_with_height() {
        let p = OpticsParams::default();
        let s = fresnel_series(&p);
        for series in &s {
            for w in series.points.windows(2) {
                assert!(w[1].1 >= w[0].1, "{}", series.name);
            }
            assert!(series.points[0].1 > 0.04 && series.points[0].1 < 0.05);
        }
        // Top to bottom: at one distance taller objects are seen more steeply, so reflect less.
        for pair in s.windows(2) {
            assert!(pair[1].points[200].1 < pair[0].points[200].1);
        }
    }

    #[test]
    fn fig7_draws_every_plane_below_the_floor() {
        let p = OpticsParams::default();
        let fit = fit_planes(&p, 16, &FitDomain::default(), PlaneOrientation::Tilted).unwrap();
        let s = planes_diagram_series(&fit);
        assert_eq!(s.len(), 2 + 16 + 1);
        assert_eq!(s[1].points, vec![(0.0, 1.65)]);
        for plane in &s[2..18] {
            assert!(plane
                .points
                .iter()
                .all(|&(_, y)| y <= -FOLD_HEIGHT_M + 1e-12));
            // Tilted planes go deeper with distance.
            assert!(plane.points.last().unwrap().1 < plane.points[0].1);
        }
        let named = s.iter().filter(|x| !x.name.is_empty()).count();
        assert_eq!(named, 4, "floor, eye, one entry for all planes, eye ray");
    }

    #[test]
    fn fit_error_falls_with_plane_count() {
        let s = fit_error_series(&OpticsParams::default(), &FitDomain::default()).unwrap();
        assert_eq!(s.len(), 4);
        let rms_tilted = &s[0].points;
        assert_eq!(rms_tilted.len(), 11);
        assert_eq!(rms_tilted.last().unwrap().0, 1024.0);
        // The documented plateau (docs/model.md): about 0.014 RMS from 64 planes on.
        let at64 = rms_tilted.iter().find(|p| p.0 == 64.0).unwrap().1;
        assert!((at64 - 0.0146).abs() < 0.002, "RMS at 64 planes {at64}");
        assert!(rms_tilted[0].1 > 2.0 * at64);
    }
}
