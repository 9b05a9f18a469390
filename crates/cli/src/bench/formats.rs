//! The formats `glossy bench` writes its report in: a plain-text table for the terminal,
//! markdown beside the paper's figure 9, CSV, and a PNG plot of a sweep.

use super::report::{BenchReport, ModeReport, RunReport};
use anyhow::{Context, Result};

/// The paper's figure 9 in frames per second, for the reference column of the markdown table.
const PAPER_FPS: &[(&str, f64, f64)] = &[
    ("none", 43.0, 20.0),
    ("mirror", 31.0, 13.0),
    ("glossy-64", 30.0, 11.0),
    ("glossy-128", 30.0, 11.0),
];

fn passes_text(mode: &ModeReport) -> String {
    mode.passes
        .iter()
        .map(|p| format!("{} {:.2}", p.name, p.ms_median))
        .collect::<Vec<_>>()
        .join(", ")
}

fn ratio_text(ratio: Option<f64>) -> String {
    ratio.map_or_else(|| "-".into(), |r| format!("{r:.3}"))
}

/// `, reflectors: ...` for a run of `--sweep reflectors`, else nothing.
fn reflectors_text(run: &RunReport) -> String {
    match run.reflectors {
        Some(case) if case.behind_camera > 0 => format!(
            ", reflectors: the floor and {} behind the camera ({} in the scene)",
            case.behind_camera, run.reflectors_scene
        ),
        Some(case) => format!(
            ", reflectors: up to {} ({} in the scene)",
            case.asked, run.reflectors_scene
        ),
        None => String::new(),
    }
}

/// The run as a plain-text table for the terminal.
pub(super) fn text_table(report: &BenchReport) -> String {
    let mut out = format!(
        "{} ({}), clock {}, {} frames after {} warm-up\n",
        report.adapter, report.backend, report.clock, report.frames, report.warmup
    );
    for run in &report.runs {
        out += &format!(
            "\n{}x{}, {} scene triangles{}\n{:<16} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>10} {:>10}  passes (ms)\n",
            run.size[0],
            run.size[1],
            run.triangles_scene,
            reflectors_text(run),
            "mode",
            "fps",
            "median ms",
            "min ms",
            "max ms",
            "x none",
            "x mirror",
            "triangles",
            "reflectors"
        );
        for m in &run.modes {
            out += &format!(
                "{:<16} {:>8.1} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>8} {:>10} {:>10.2}  {}\n",
                m.name,
                m.fps,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                ratio_text(m.ratio_to_none),
                ratio_text(m.ratio_to_mirror),
                m.triangles,
                m.culling.reflectors_drawn,
                passes_text(m)
            );
        }
        out += &lod_table(run, false);
    }
    out
}

/// The run as markdown, the paper's four columns next to its figure 9.
pub(super) fn markdown(report: &BenchReport) -> String {
    let mut out = format!(
        "Adapter: **{}** ({}, {}); clock: {}; scene `{}`; {} frames after {} warm-up; camera path: {}.\n",
        report.adapter,
        report.backend,
        report.driver,
        report.clock,
        report.scene,
        report.frames,
        report.warmup,
        report.camera_path
    );
    for run in &report.runs {
        out += &format!(
            "\n**{}x{}, {} scene triangles{}**\n\n| mode | fps | frame ms (median) | min | max | × none | × mirror | triangles drawn | reflectors drawn | paper GeForce 4 Ti fps | paper GeForce 2 Go fps | per-pass ms (median) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
            run.size[0], run.size[1], run.triangles_scene, reflectors_text(run)
        );
        for m in &run.modes {
            let paper = PAPER_FPS.iter().find(|(name, _, _)| *name == m.name);
            let (gf4, gf2) = paper.map_or(("".to_string(), "".to_string()), |(_, a, b)| {
                (format!("{a}"), format!("{b}"))
            });
            out += &format!(
                "| `{}` | {:.1} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {:.2} | {} | {} | {} |\n",
                m.name,
                m.fps,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                ratio_text(m.ratio_to_none),
                ratio_text(m.ratio_to_mirror),
                m.triangles,
                m.culling.reflectors_drawn,
                gf4,
                gf2,
                passes_text(m)
            );
        }
        out += &lod_table(run, true);
    }
    out
}

/// Per pass and mode: triangles, draw calls and the objects drawn at each level of detail,
/// after the chains' build time (issue 24).
fn lod_table(run: &RunReport, markdown: bool) -> String {
    let mut out = match &run.lod {
        Some(lod) => format!(
            "\nreflection LOD: {} levels of {:?} triangles, built in {:.2} s\n",
            lod.triangles_per_level.len(),
            lod.triangles_per_level,
            lod.build_s
        ),
        None => "\nreflection LOD: off\n".to_string(),
    };
    let rows = run.modes.iter().map(|m| {
        let c = &m.culling;
        let depth = run.lod.as_ref().map_or(1, |l| l.triangles_per_level.len());
        let levels: Vec<String> = c.reflected_lod_objects
            [..depth.min(c.reflected_lod_objects.len())]
            .iter()
            .map(|n| format!("{n:.0}"))
            .collect();
        [
            m.name.clone(),
            format!("{:.0}", c.main_triangles),
            format!("{:.1}", c.main_draw_calls),
            format!("{:.0}", c.reflected_triangles),
            format!("{:.1}", c.reflected_draw_calls),
            levels.join(" / "),
        ]
    });
    let header = [
        "mode",
        "main triangles",
        "main draws",
        "mirrored triangles",
        "mirrored draws",
        "mirrored objects per level",
    ];
    if markdown {
        out += &format!(
            "\n| {} |\n|---|---:|---:|---:|---:|---|\n",
            header.join(" | ")
        );
        for row in rows {
            out += &format!("| {} |\n", row.join(" | "));
        }
    } else {
        let line = |r: &[String]| {
            format!(
                "{:<16} {:>14} {:>10} {:>18} {:>14}  {}\n",
                r[0], r[1], r[2], r[3], r[4], r[5]
            )
        };
        out += &line(&header.map(String::from));
        for row in rows {
            out += &line(&row);
        }
    }
    out
}

/// One CSV row per run and mode.
pub(super) fn csv(report: &BenchReport) -> String {
    let mut out = String::from(
        "width,height,detail,reflectors_asked,reflectors_behind_camera,triangles_scene,mode,triangles,reflectors_drawn,frame_ms_median,frame_ms_min,frame_ms_max,fps,cpu_frame_ms_median,ratio_to_mirror,ratio_to_none\n",
    );
    for run in &report.runs {
        for m in &run.modes {
            out += &format!(
                "{},{},{},{},{},{},{},{},{:.3},{:.4},{:.4},{:.4},{:.3},{:.4},{},{}\n",
                run.size[0],
                run.size[1],
                run.detail.map_or_else(String::new, |d| d.to_string()),
                run.reflectors
                    .map_or_else(String::new, |c| c.asked.to_string()),
                run.reflectors
                    .map_or_else(String::new, |c| c.behind_camera.to_string()),
                run.triangles_scene,
                m.name,
                m.triangles,
                m.culling.reflectors_drawn,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                m.fps,
                m.cpu_frame_ms_median,
                m.ratio_to_mirror
                    .map_or_else(String::new, |r| format!("{r:.4}")),
                m.ratio_to_none
                    .map_or_else(String::new, |r| format!("{r:.4}"))
            );
        }
    }
    out
}

/// Frame time per mode against the sweep's variable (for `reflectors`, the reflectors the
/// run's modes drew per frame, on the visible runs; the out-of-view run is in the table).
pub(super) fn plot(report: &BenchReport, path: &std::path::Path) -> Result<()> {
    let sweep = report.sweep.as_deref();
    let mut names: Vec<&str> = Vec::new();
    for run in &report.runs {
        for m in &run.modes {
            if !names.contains(&m.name.as_str()) {
                names.push(&m.name);
            }
        }
    }
    let x_of = |run: &RunReport| match sweep {
        Some("size") => Some(f64::from(run.size[0]) * f64::from(run.size[1]) / 1e6),
        Some("reflectors") => run.reflectors.filter(|c| c.behind_camera == 0).map(|_| {
            run.modes
                .iter()
                .map(|m| m.culling.reflectors_drawn)
                .fold(0.0, f64::max)
        }),
        _ => Some(run.triangles_scene as f64 / 1e3),
    };
    let series: Vec<glossy_plot::Series> = names
        .iter()
        .map(|name| {
            glossy_plot::Series::new(
                *name,
                report.runs.iter().filter_map(|run| {
                    let m = run.modes.iter().find(|m| m.name == *name)?;
                    Some((x_of(run)?, m.frame_ms_median))
                }),
            )
        })
        .collect();
    let frame_ms = "median frame time (ms)";
    let (variable, x_axis, y_axis) = match sweep {
        Some("size") => (
            "image size",
            glossy_plot::Axis::log("megapixels"),
            glossy_plot::Axis::log(frame_ms),
        ),
        // Times within a factor of two: a linear axis, starting at zero, reads better.
        Some("reflectors") => (
            "reflectors",
            glossy_plot::Axis::linear("reflectors drawn per frame (glossy modes)"),
            glossy_plot::Axis::linear(frame_ms),
        ),
        _ => (
            "scene triangles",
            glossy_plot::Axis::log("scene triangles (thousands)"),
            glossy_plot::Axis::log(frame_ms),
        ),
    };
    // The adapter's name without its parenthesised details keeps the title inside the image.
    let adapter = report.adapter.split(" (").next().unwrap_or(&report.adapter);
    let chart = glossy_plot::Chart::new(
        format!("glossy bench, {adapter}: frame time against {variable}"),
        x_axis,
        y_axis,
    );
    glossy_plot::line_chart_png(path, &chart, &series).context("drawing the plot")
}
