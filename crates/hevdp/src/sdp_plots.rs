//! PNG slices of the stochastic DP policy (`hevdp sdp`): the optimal TSR as colour over (vehicle
//! speed, wheel power demand) at three SOCs, and over (SOC, wheel power demand) at three speeds.
//! Same conventions as [`crate::plots`]: plotters with DejaVu Sans loaded by
//! [`crate::plots::ensure_font`], Okabe-Ito colours, 1200 px wide.
//!
//! - `sdp_policy_by_speed.png`: TSR(P, v) at SOC 0.45, 0.55, 0.65;
//! - `sdp_policy_by_soc.png`: TSR(P, SOC) at 5, 15 and 25 m/s.
//!
//! Colour by mode ([`tsr_color`]): green = electric drive (TSR 0), yellow to vermillion = torque
//! assist (0 < TSR < 1), blue = engine only (TSR 1), light to dark purple = the engine also
//! charges (1 < TSR <= 2).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use hev_tables::{Table, TableSet};
use plotters::element::Rectangle;
use plotters::prelude::{
    BitMapBackend, ChartBuilder, Color, IntoDrawingArea, RGBColor, Text, WHITE,
};
use plotters::style::{IntoFont, TextStyle};

use crate::plots::{PlotFile, WIDTH, ensure_font};
use crate::sdp::{AXES, TSR_TABLE};

const FAMILY: &str = "sans-serif";
const DARK: RGBColor = RGBColor(40, 40, 40);

/// Colour of a TSR, by mode: green = electric (0), yellow to vermillion = torque assist (0, 1),
/// blue = engine only (1), light to dark purple = the engine also charges (1, 2].
pub fn tsr_color(tsr: f64) -> RGBColor {
    const EPS: f64 = 1e-9;
    let mix = |a: (u8, u8, u8), b: (u8, u8, u8), s: f64| {
        let m = |x: u8, y: u8| (f64::from(x) + s * (f64::from(y) - f64::from(x))).round() as u8;
        RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
    };
    let t = tsr.clamp(0.0, 2.0);
    if t <= EPS {
        RGBColor(0, 158, 115)
    } else if t < 1.0 - EPS {
        mix((240, 228, 66), (213, 94, 0), t)
    } else if t <= 1.0 + EPS {
        RGBColor(0, 114, 178)
    } else {
        mix((225, 190, 215), (140, 50, 110), t - 1.0)
    }
}

fn text(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// A slice: x values (breakpoints of one axis), y = demand breakpoints, value at (x, y).
struct Slice {
    caption: String,
    x_desc: String,
    xs: Vec<f64>,
    ys: Vec<f64>,
    value: Box<dyn Fn(f64, f64) -> f64>,
}

/// Cell edges halfway between breakpoints (the ends extended by half a step).
fn edges(v: &[f64]) -> Vec<f64> {
    let mut e = Vec::with_capacity(v.len() + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    let n = v.len();
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

fn render(path: &Path, title: &str, footnote: &str, slices: &[Slice]) -> anyhow::Result<PlotFile> {
    ensure_font()?;
    let height = 520;
    {
        let root = BitMapBackend::new(path, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, rest) = root.split_vertically(40);
        top.draw(&Text::new(title.to_string(), (16, 8), text(24)))?;
        let (body, foot) = rest.split_vertically(height - 40 - 58);
        foot.draw(&Text::new(footnote.to_string(), (16, 6), text(14)))?;
        // Legend of the colours.
        let legend = [
            (0.0, "TSR 0: electric"),
            (0.1, "0.1"),
            (0.9, "0.9: assist"),
            (1.0, "1: engine only"),
            (1.1, "1.1"),
            (2.0, "2: engine charges"),
        ];
        for (k, (t, label)) in legend.iter().enumerate() {
            let x = 16 + 190 * k as i32;
            foot.draw(&Rectangle::new(
                [(x, 30), (x + 22, 46)],
                tsr_color(*t).filled(),
            ))?;
            foot.draw(&Text::new(label.to_string(), (x + 28, 30), text(14)))?;
        }
        let panels = body.split_evenly((1, slices.len()));
        for (area, s) in panels.iter().zip(slices) {
            let xe = edges(&s.xs);
            let ye = edges(&s.ys);
            let mut chart = ChartBuilder::on(area)
                .caption(&s.caption, text(18))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0] / 1e3..ye[ye.len() - 1] / 1e3)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(&s.x_desc)
                .y_desc("wheel power demand, kW")
                .label_style(text(14))
                .axis_desc_style(text(15))
                .draw()?;
            let mut cells = Vec::with_capacity(s.xs.len() * s.ys.len());
            for (a, &x) in s.xs.iter().enumerate() {
                for (b, &y) in s.ys.iter().enumerate() {
                    let v = (s.value)(x, y);
                    cells.push(Rectangle::new(
                        [(xe[a], ye[b] / 1e3), (xe[a + 1], ye[b + 1] / 1e3)],
                        tsr_color(v).filled(),
                    ));
                }
            }
            chart.draw_series(cells)?;
            chart.draw_series(std::iter::once(plotters::element::PathElement::new(
                vec![(xe[0], 0.0), (xe[xe.len() - 1], 0.0)],
                DARK.stroke_width(1),
            )))?;
        }
        root.present()
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(PlotFile {
        path: path.to_path_buf(),
        width: WIDTH,
        height,
    })
}

/// Writes the two policy figures into `dir`.
pub fn policy_plots(dir: &Path, set: &TableSet) -> anyhow::Result<Vec<PlotFile>> {
    ensure_font()?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let table: Table = set.get_with_axes(TSR_TABLE, &AXES)?.clone();
    let demand = table.axes[0].breakpoints.clone();
    let socs = table.axes[1].breakpoints.clone();
    let speeds = table.axes[2].breakpoints.clone();
    let p = &set.provenance;
    let foot = format!(
        "trained on {} ({} {}); value at rest {:.1} {}",
        p.cycle, p.tool, p.tool_version, p.dp_cost, p.dp_cost_unit
    );
    let by_speed: Vec<Slice> = [0.45, 0.55, 0.65]
        .into_iter()
        .map(|soc| {
            let t = table.clone();
            Slice {
                caption: format!("SOC {soc:.2}"),
                x_desc: "vehicle speed, m/s".into(),
                xs: speeds.clone(),
                ys: demand.clone(),
                value: Box::new(move |v, d| t.eval(&[d, soc, v])),
            }
        })
        .collect();
    let by_soc: Vec<Slice> = [5.0, 15.0, 25.0]
        .into_iter()
        .map(|v| {
            let t = table.clone();
            Slice {
                caption: format!("{v:.0} m/s ({:.0} km/h)", v * 3.6),
                x_desc: "SOC".into(),
                xs: socs.clone(),
                ys: demand.clone(),
                value: Box::new(move |soc, d| t.eval(&[d, soc, v])),
            }
        })
        .collect();
    let mut files = Vec::new();
    let path: PathBuf = dir.join("sdp_policy_by_speed.png");
    files.push(render(
        &path,
        "Stochastic DP policy: TSR by wheel power demand and speed",
        &foot,
        &by_speed,
    )?);
    let path = dir.join("sdp_policy_by_soc.png");
    files.push(render(
        &path,
        "Stochastic DP policy: TSR by wheel power demand and SOC",
        &foot,
        &by_soc,
    )?);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_hit_their_stops() {
        assert_eq!(tsr_color(0.0), RGBColor(0, 158, 115));
        assert_eq!(tsr_color(1.0), RGBColor(0, 114, 178));
        assert_eq!(tsr_color(2.0), RGBColor(140, 50, 110));
        assert_eq!(tsr_color(5.0), tsr_color(2.0));
        assert_ne!(tsr_color(0.1), tsr_color(0.0));
        assert_eq!(edges(&[0.0, 1.0, 2.0]), vec![-0.5, 0.5, 1.5, 2.5]);
    }
}
