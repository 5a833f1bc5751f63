//! `omniwarp info --plot`: the lens curve and the invpol error against the exact inverse, drawn
//! into one PNG (two panels sharing the radius axis).

use std::path::Path;

use omniwarp::camera::LensProfile;
use omniwarp::{ImageBuf, OcamModel, PixelFormat};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::{font, Error, Result};

/// What the plot draws: a calibration's report.
pub use omniwarp::report::CalibrationReport as Report;

/// Picture width in pixels.
pub const WIDTH: u32 = 1200;
/// Picture height in pixels.
pub const HEIGHT: u32 = 1000;

/// The error axis spans at most this many decades below its top (the error near the optical
/// axis falls to ~1e-12 px and would squeeze the interesting range).
const MAX_DECADES: f64 = 8.0;

/// The off-axis angle of the lens at `rho`, in degrees.
fn angle_at(m: &OcamModel, rho: f64) -> f64 {
    m.off_axis_angle(rho).to_degrees()
}

/// Text of `size` px in `color`, anchored at (`h`, `v`).
fn label(size: u32, color: &RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle {
        font: (font::FAMILY, size).into_font(),
        color: color.to_backend_color(),
        pos: Pos::new(h, v),
    }
}

/// Shortens a long path from the left so the title fits.
fn elide_left(s: &str, max_chars: usize) -> String {
    let n = s.chars().count();
    if n <= max_chars {
        return s.to_string();
    }
    let tail: String = s.chars().skip(n + 1 - max_chars).collect();
    format!("…{tail}")
}

/// Draws the plot of `report` (calibration `file`) into an RGB8 buffer of WIDTH x HEIGHT.
pub fn render(report: &Report, file: &str) -> Result<ImageBuf> {
    let (Some(m), Some(invpol)) = (report.model.ocam(), report.invpol) else {
        return Err(Error::NoInversePolynomial(report.model.kind()));
    };
    let data = LensProfile::new(m);
    let mut rgb = vec![0u8; WIDTH as usize * HEIGHT as usize * 3];
    {
        let root = font::Canvas::new(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE)?;
        let fov = &report.fov;
        let fov_text = format!(
            " — field of view {:.1}° horizontal, {:.1}° vertical, {:.1}° diagonal",
            fov.horizontal_deg, fov.vertical_deg, fov.diagonal_deg
        );
        // The path is shortened from the left until the title fits the picture.
        let title_style = TextStyle::from((font::FAMILY, 24).into_font());
        let mut keep = file.chars().count();
        let mut title = format!("{file}{fov_text}");
        while keep > 1 && root.estimate_text_size(&title, &title_style)?.0 + 80 > WIDTH {
            keep -= 1;
            title = format!("{}{fov_text}", elide_left(file, keep));
        }
        let root = root.titled(&title, title_style)?;
        let (top, bottom) = root.split_vertically(HEIGHT as i32 / 2 - 20);

        let grey = RGBColor(110, 110, 110);
        let marker = ShapeStyle::from(&grey).stroke_width(1);
        let x_range = 0.0..data.corner * 1.02;
        // Marked radii (no inscribed circle when the centre is outside the image). A note sits
        // left of its line, or right of it in the left half of the plot so it stays inside.
        let markers: Vec<(f64, &str)> = [
            (data.inscribed, "inscribed circle"),
            (data.corner, "corner"),
        ]
        .into_iter()
        .filter(|&(rho, _)| rho > 0.0)
        .collect();
        let beside = |rho: f64, gap: f64| {
            if rho < data.corner * 0.5 {
                (rho + data.corner * gap, HPos::Left)
            } else {
                (rho - data.corner * gap, HPos::Right)
            }
        };

        // Panel 1: the lens curve.
        let theta_max = data.curve.iter().map(|p| p.1).fold(90.0, f64::max);
        let y_top = (theta_max * 1.1).ceil();
        let mut chart = ChartBuilder::on(&top)
            .caption(
                format!(
                    "Lens curve: off-axis angle against sensor radius (largest in the image {:.2}°)",
                    fov.max_off_axis_deg
                ),
                (font::FAMILY, 19),
            )
            .margin(12)
            .margin_right(30)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(x_range.clone(), 0.0..y_top)?;
        chart
            .configure_mesh()
            .x_desc("sensor radius ρ (px)")
            .y_desc("off-axis angle θ (degrees)")
            .axis_desc_style((font::FAMILY, 17))
            .label_style((font::FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
        chart.draw_series(DashedLineSeries::new(
            [(0.0, 90.0), (data.corner * 1.02, 90.0)],
            6,
            4,
            marker,
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            "90° (sideways)",
            (data.corner * 0.01, 90.0),
            label(14, &grey, HPos::Left, VPos::Bottom),
        )))?;
        chart.draw_series(LineSeries::new(
            data.curve.iter().copied(),
            BLUE.stroke_width(2),
        ))?;
        for (i, &(rho, name)) in markers.iter().enumerate() {
            chart.draw_series(DashedLineSeries::new(
                [(rho, 0.0), (rho, y_top)],
                6,
                4,
                marker,
            ))?;
            chart.draw_series(std::iter::once(Circle::new(
                (rho, angle_at(m, rho)),
                4,
                BLUE.filled(),
            )))?;
            // Notes at different heights, so that they never overlap.
            let text = format!("{name}: ρ = {:.1} px, θ = {:.2}°", rho, angle_at(m, rho));
            let (x, h) = beside(rho, 0.008);
            chart.draw_series(std::iter::once(Text::new(
                text,
                (x, y_top * (0.16 - 0.08 * i as f64)),
                label(15, &BLACK, h, VPos::Center),
            )))?;
        }

        // Panel 2: invpol world2cam against the exact inverse, log scale.
        let reported = invpol.max_px;
        let positive = || {
            data.error
                .iter()
                .map(|p| p.1)
                .chain([reported])
                .filter(|&e| e > 0.0)
        };
        let e_max = positive().fold(0.0, f64::max);
        let e_min = positive().fold(f64::INFINITY, f64::min);
        let (lo, hi) = if e_max > 0.0 {
            // The decade strictly above the largest error, so the curve never touches the top.
            let hi = 10f64.powf(e_max.log10().floor() + 1.0);
            let lo = 10f64
                .powf(e_min.log10().floor())
                .max(hi * 10f64.powf(-MAX_DECADES));
            (lo, hi)
        } else {
            (1e-12, 1.0)
        };
        let mut chart = ChartBuilder::on(&bottom)
            .caption(
                "invpol error: |world2cam (invpol) − exact inverse| per radius, worst azimuth",
                (font::FAMILY, 19),
            )
            .margin(12)
            .margin_right(30)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(x_range, (lo..hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("sensor radius ρ (px)")
            .y_desc("pixel error (px, log scale)")
            .axis_desc_style((font::FAMILY, 17))
            .label_style((font::FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for &(rho, name) in &markers {
            chart.draw_series(DashedLineSeries::new([(rho, lo), (rho, hi)], 6, 4, marker))?;
            let (x, h) = beside(rho, 0.006);
            chart.draw_series(std::iter::once(Text::new(
                name,
                (x, hi),
                label(14, &grey, h, VPos::Top),
            )))?;
        }
        if reported > 0.0 {
            chart.draw_series(DashedLineSeries::new(
                [(0.0, reported), (data.corner * 1.02, reported)],
                6,
                4,
                ShapeStyle::from(&RGBColor(200, 120, 0)).stroke_width(1),
            ))?;
            chart.draw_series(std::iter::once(Text::new(
                format!(
                    "round trip over every pixel: max {reported:.2e} px, RMS {:.2e} px",
                    invpol.rms_px
                ),
                (data.corner * 0.01, reported),
                label(14, &RGBColor(160, 90, 0), HPos::Left, VPos::Bottom),
            )))?;
        }
        chart.draw_series(LineSeries::new(
            data.error.iter().map(|&(r, e)| (r, e.max(lo))),
            RED.stroke_width(2),
        ))?;
        root.present()?;
    }
    Ok(ImageBuf::from_bytes(WIDTH, HEIGHT, PixelFormat::Rgb8, rgb)?)
}

/// Draws the plot and writes it to `path` atomically (temporary file, then rename).
pub fn write(report: &Report, file: &str, path: &Path) -> Result<()> {
    let img = render(report, file)?;
    Ok(omniwarp::io::image::write(&img, path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elides_long_paths_from_the_left() {
        assert_eq!(elide_left("abc", 5), "abc");
        assert_eq!(elide_left("abcdefgh", 5), "…efgh");
    }
}
