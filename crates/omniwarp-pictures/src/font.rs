//! The font compiled into the binary for plots and contact sheets, and the plotters backend
//! that draws with it.
//!
//! The font is a subset of DejaVu Sans (Bitstream Vera licence; `assets/fonts/SOURCE.md`), so
//! text needs no system font library. [`Canvas`] is plotters' RGB bitmap backend with its text
//! drawn here by ab_glyph: plotters 0.3.7's own ab_glyph text drops each glyph's side bearing
//! and rounds its offsets toward zero, which leaves letters visibly uneven (`e xact`).

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use plotters::backend::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// The TrueType file.
pub const TTF: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans-subset.ttf");

/// The family name to put in text styles (the only font there is; any name draws with it).
pub const FAMILY: &str = "sans-serif";

/// The parsed font, or `None` if the embedded file does not parse (tested never to happen).
fn face() -> Option<&'static FontRef<'static>> {
    static FACE: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FACE.get_or_init(|| FontRef::try_from_slice(TTF).ok())
        .as_ref()
}

/// The advance width of `text` at `size` px, with kerning.
fn advance<F: Font>(font: &ab_glyph::PxScaleFont<F>, text: &str) -> f32 {
    let mut prev = None;
    let mut x = 0.0;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            x += font.kern(p, id);
        }
        x += font.h_advance(id);
        prev = Some(id);
    }
    x
}

/// A text-drawing failure (the embedded font did not parse).
#[derive(Debug)]
struct NoFont;

impl std::fmt::Display for NoFont {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("internal: the embedded font does not parse")
    }
}

impl std::error::Error for NoFont {}

/// An RGB8 bitmap (`width * height * 3` bytes, row-major) that plotters draws into, with text
/// from the embedded font: kerned, subpixel-positioned, anti-aliased, rotated by quarter turns.
pub struct Canvas<'a> {
    inner: BitMapBackend<'a>,
}

impl<'a> Canvas<'a> {
    /// Draws into `rgb`, which must hold exactly `width * height * 3` bytes.
    pub fn new(rgb: &'a mut [u8], (width, height): (u32, u32)) -> Self {
        Canvas {
            inner: BitMapBackend::with_buffer(rgb, (width, height)),
        }
    }
}

type Error<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for Canvas<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), Error<'a>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), Error<'a>> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, p: BackendCoord, color: BackendColor) -> Result<(), Error<'a>> {
        self.inner.draw_pixel(p, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        centre: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_circle(centre, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), Error<'a>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    /// Width = kerned advance, height = ascent - descent (the line box), at the style's size.
    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), Error<'a>> {
        let font = face()
            .ok_or_else(|| DrawingErrorKind::FontError(Box::new(NoFont)))?
            .as_scaled(PxScale::from(style.size() as f32));
        let height = font.ascent() - font.descent();
        Ok((advance(&font, text).ceil() as u32, height.ceil() as u32))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), Error<'a>> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let font = face()
            .ok_or_else(|| DrawingErrorKind::FontError(Box::new(NoFont)))?
            .as_scaled(PxScale::from(style.size() as f32));
        // Anchor the line box (advance x ascent - descent) at `pos`, in unrotated text
        // coordinates; the baseline is `ascent` below the box's top.
        let (width, height) = (advance(&font, text), font.ascent() - font.descent());
        let anchor = style.anchor();
        let left = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let top = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let baseline = top + font.ascent();
        let turn = style.transform();
        let mut caret = left;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                caret += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(font.scale(), point(caret, baseline));
            caret += font.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                continue; // a space, or a character the subset lacks
            };
            let b = outline.px_bounds();
            let mut result = Ok(());
            outline.draw(|x, y, coverage| {
                if result.is_err() || coverage <= 0.0 {
                    return;
                }
                let (dx, dy) = turn.transform(b.min.x as i32 + x as i32, b.min.y as i32 + y as i32);
                let ink = BackendColor {
                    alpha: color.alpha * f64::from(coverage.min(1.0)),
                    rgb: color.rgb,
                };
                result = self.inner.draw_pixel((pos.0 + dx, pos.1 + dy), ink);
            });
            result?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn the_embedded_font_parses_and_has_the_plot_characters() -> anyhow::Result<()> {
        let f = face().ok_or(NoFont)?;
        for c in "Aaz09.,°θρ−…≈≤≥µé".chars() {
            assert_ne!(f.glyph_id(c).0, 0, "{c:?} missing from the subset");
        }
        Ok(())
    }

    /// The ink of "x.x" sits on one baseline: the dot's bottom row is the x's bottom row.
    #[test]
    fn glyphs_share_the_baseline() -> anyhow::Result<()> {
        let (w, h) = (120u32, 60u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        {
            let root = Canvas::new(&mut rgb, (w, h)).into_drawing_area();
            root.draw(&Text::new("x.x", (10, 10), (FAMILY, 40).into_font()))?;
            root.present()?;
        }
        let dark = |x: u32, y: u32| rgb[((y * w + x) * 3) as usize] < 128;
        let bottom = |x0: u32, x1: u32| {
            (0..h)
                .rev()
                .find(|&y| (x0..x1).any(|x| dark(x, y)))
                .unwrap_or(0)
        };
        let cols: Vec<u32> = (0..w).filter(|&x| (0..h).any(|y| dark(x, y))).collect();
        anyhow::ensure!(!cols.is_empty(), "nothing drawn");
        // The three glyphs are separated by blank columns.
        let mut runs = vec![(cols[0], cols[0])];
        for &x in &cols[1..] {
            let last = runs.last_mut().expect("non-empty");
            if x == last.1 + 1 {
                last.1 = x;
            } else {
                runs.push((x, x));
            }
        }
        anyhow::ensure!(runs.len() == 3, "expected 3 glyphs, found runs {runs:?}");
        let base: Vec<u32> = runs.iter().map(|&(a, b)| bottom(a, b + 1)).collect();
        anyhow::ensure!(
            base.iter().all(|&y| y.abs_diff(base[0]) <= 1),
            "bottom rows {base:?} differ"
        );
        Ok(())
    }
}
