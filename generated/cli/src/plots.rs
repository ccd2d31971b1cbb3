//! SVG figures of a trajectory: those the model declares (`[figures.NAME]`: the paper's
//! Fig. 4 and Fig. 5 for the converter), and every output against time.

use anyhow::Context as _;
use graphsim_core::sim::Trajectory;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Writes the figures into `dir` and returns their paths.
pub fn write_figures(
    dir: &Path,
    graph: &graphsim_core::Graph,
    names: &[String],
    trajectory: &Trajectory,
) -> anyhow::Result<Vec<PathBuf>> {
    let model = graph.model().name.as_str();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let rows = trajectory.rows();
    let column = |name: &str| {
        names
            .iter()
            .position(|n| n == name)
            .map(|i| rows.iter().map(|r| r.outputs[i]).collect::<Vec<f64>>())
    };
    let time: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let mut written = Vec::new();
    // The figures the model asks for (the paper's Fig. 4 and 5 for the converter); the
    // check made sure that each draws outputs the run has.
    for declared in &graph.model().figures {
        let Some(x) = column(&declared.x) else {
            continue;
        };
        let Some(curves) = declared
            .curves
            .iter()
            .map(|c| Some((c.label.as_str(), column(&c.output)?)))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        let curves: Vec<(&str, &Vec<f64>)> = curves.iter().map(|(l, v)| (*l, v)).collect();
        let path = dir.join(format!("{model}_{}.svg", declared.name));
        figure(
            &path,
            &declared.title,
            &declared.x_label,
            &declared.y_label,
            &x,
            &curves,
        )?;
        written.push(path);
    }
    // States (and named variables) against time, one figure each, grouped by name.
    for (i, name) in names.iter().enumerate() {
        let values: Vec<f64> = rows.iter().map(|r| r.outputs[i]).collect();
        if values.iter().all(|v| !v.is_finite()) {
            continue;
        }
        let path = dir.join(format!("{model}_{name}.svg"));
        let label = match unit_of(graph, name) {
            Some(unit) if !unit.is_empty() => format!("{name} [{unit}]"),
            _ => name.clone(),
        };
        let title = format!("{name} against time");
        figure(
            &path,
            &title,
            "t [s]",
            &label,
            &time,
            &[(name.as_str(), &values)],
        )?;
        written.push(path);
    }
    Ok(written)
}

/// The unit of an output: a named variable's from its edge's domain, an output's as written.
pub fn unit_of(graph: &graphsim_core::Graph, name: &str) -> Option<String> {
    if let Some(v) = graph.model().variables.iter().find(|v| v.name == name) {
        let e = graph.edge_index(&v.edge)?;
        return Some(graph.domain_of_edge(e).variable(v.variable).unit.clone());
    }
    if let Some(o) = graph.model().outputs.iter().find(|o| o.name == name) {
        return Some(o.unit.clone());
    }
    (0..graph.model().edges.len()).find_map(|e| {
        [
            graphsim_core::VariableKind::Through,
            graphsim_core::VariableKind::Across,
        ]
        .into_iter()
        .find(|&k| graph.edge_variable_name(e, k) == name)
        .map(|k| graph.domain_of_edge(e).variable(k).unit.clone())
    })
}

fn bounds(values: &[&[f64]]) -> (f64, f64) {
    let finite = values
        .iter()
        .flat_map(|v| v.iter())
        .copied()
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

pub fn figure(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    curves: &[(&str, &Vec<f64>)],
) -> anyhow::Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let (x0, x1) = bounds(&[x]);
        let ys: Vec<&[f64]> = curves.iter().map(|(_, v)| v.as_slice()).collect();
        let (y0, y1) = bounds(&ys);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;
        let palette = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(140, 86, 75),
        ];
        for (k, (label, values)) in curves.iter().enumerate() {
            let color = palette[k % palette.len()];
            let points = x
                .iter()
                .copied()
                .zip(values.iter().copied())
                .filter(|(a, b)| a.is_finite() && b.is_finite());
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))?
                .label(*label)
                .legend(move |(px, py)| {
                    PathElement::new(vec![(px, py), (px + 20, py)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    crate::output::write_file(path, svg.as_bytes())?;
    Ok(())
}
