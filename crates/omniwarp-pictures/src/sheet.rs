//! A contact sheet: images scaled to one height, side by side in rows of up to three, each with
//! its label underneath in the embedded font.

use image::{imageops, Rgb, RgbImage};
use omniwarp::ImageBuf;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::font;

/// Tiles per row; more wrap onto further rows.
pub const TILES_PER_ROW: usize = 3;

/// Space around and between tiles, pixels.
const GAP: u32 = 12;

/// Widest tile accepted, as a multiple of the tile height (wider ones are squeezed to it, so a
/// degenerate 10000 x 1 image cannot make the sheet absurdly wide).
const MAX_ASPECT: u32 = 8;

/// Sheet background (white) and label colour (black).
const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);

/// Label size in pixels for a tile height: readable under small tiles, not huge under big ones.
fn label_size(tile_height: u32) -> u32 {
    (tile_height / 14).clamp(14, 30)
}

/// `img` scaled to `height` pixels, keeping its aspect ratio (within [`MAX_ASPECT`]).
fn scale_to_height(img: &RgbImage, height: u32) -> RgbImage {
    if img.width() == 0 || img.height() == 0 {
        return RgbImage::from_pixel(height, height, Rgb([128, 128, 128]));
    }
    let width = (u64::from(img.width()) * u64::from(height) + u64::from(img.height()) / 2)
        / u64::from(img.height());
    let width = width.clamp(1, u64::from(height) * u64::from(MAX_ASPECT)) as u32;
    if (width, height) == img.dimensions() {
        return img.clone();
    }
    imageops::resize(img, width, height, imageops::FilterType::Triangle)
}

/// One label to draw: text, centre column, top row, widest it may be.
struct Label<'a> {
    text: &'a str,
    centre_x: u32,
    top: u32,
    max_width: u32,
}

/// The tiles scaled to `tile_height` (at least 1), in rows of up to [`TILES_PER_ROW`], each row
/// centred, each tile's label centred under it (shortened with "…" when wider than the tile).
/// An empty list gives a small blank sheet; an empty tile shows as a grey square.
pub fn contact_sheet(tiles: &[(String, RgbImage)], tile_height: u32) -> RgbImage {
    let th = tile_height.max(1);
    let scaled: Vec<RgbImage> = tiles
        .iter()
        .map(|(_, img)| scale_to_height(img, th))
        .collect();
    let size = label_size(th);
    let band = size * 3 / 2 + GAP / 2;
    let rows: Vec<&[RgbImage]> = scaled.chunks(TILES_PER_ROW).collect();
    let row_width = |row: &[RgbImage]| {
        row.iter().map(RgbImage::width).sum::<u32>() + GAP * (row.len() as u32).saturating_sub(1)
    };
    let inner = rows.iter().map(|r| row_width(r)).max().unwrap_or(0);
    let width = inner + 2 * GAP;
    let height = rows.len() as u32 * (th + band + GAP) + GAP;
    let mut sheet = RgbImage::from_pixel(width, height, BACKGROUND);
    let mut labels = Vec::with_capacity(tiles.len());
    for (r, row) in rows.iter().enumerate() {
        let mut x = GAP + (inner - row_width(row)) / 2;
        let y = GAP + r as u32 * (th + band + GAP);
        for (c, tile) in row.iter().enumerate() {
            imageops::replace(&mut sheet, tile, i64::from(x), i64::from(y));
            labels.push(Label {
                text: &tiles[r * TILES_PER_ROW + c].0,
                centre_x: x + tile.width() / 2,
                top: y + th + GAP / 2,
                max_width: tile.width(),
            });
            x += tile.width() + GAP;
        }
    }
    // Text is best effort: a drawing failure (a bug; tested) leaves the tiles unlabelled.
    let _ = draw_labels(&mut sheet, &labels, size);
    sheet
}

fn draw_labels(sheet: &mut RgbImage, labels: &[Label], size: u32) -> crate::Result<()> {
    let (w, h) = sheet.dimensions();
    let root = font::Canvas::new(sheet, (w, h)).into_drawing_area();
    let style = TextStyle::from((font::FAMILY, size).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for l in labels {
        let mut text = l.text.to_string();
        let mut keep = text.chars().count();
        while keep > 0 && root.estimate_text_size(&text, &style)?.0 > l.max_width {
            keep -= 1;
            text = l
                .text
                .chars()
                .take(keep)
                .collect::<String>()
                .trim_end()
                .to_string()
                + "…";
        }
        root.draw(&Text::new(
            text,
            (l.centre_x as i32, l.top as i32),
            style.clone(),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Any [`ImageBuf`] as an 8-bit RGB tile ([`ImageBuf::to_rgb8`]).
pub fn to_rgb8(img: &ImageBuf) -> RgbImage {
    let rgb = img.to_rgb8();
    RgbImage::from_raw(rgb.width, rgb.height, rgb.data)
        .unwrap_or_else(|| RgbImage::new(img.width, img.height))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, c: [u8; 3]) -> RgbImage {
        RgbImage::from_pixel(w, h, Rgb(c))
    }

    #[test]
    fn four_tiles_wrap_to_two_rows_with_labels() -> anyhow::Result<()> {
        let tiles = vec![
            ("fisheye".to_string(), solid(400, 400, [200, 30, 30])),
            (
                "perspective sf = 4".to_string(),
                solid(800, 400, [30, 200, 30]),
            ),
            ("rays".to_string(), solid(200, 200, [30, 30, 200])),
            (
                "a label far too long to fit under its tile".to_string(),
                solid(100, 100, [90, 90, 90]),
            ),
        ];
        let th = 150;
        let sheet = contact_sheet(&tiles, th);
        let size = label_size(th);
        let band = size * 3 / 2 + GAP / 2;
        // Row 1: 150 + 300 + 150 wide plus gaps; row 2: one 150 px tile.
        assert_eq!(sheet.width(), 150 + 300 + 150 + 2 * GAP + 2 * GAP);
        assert_eq!(sheet.height(), 2 * (th + band + GAP) + GAP);
        assert_eq!(sheet.get_pixel(GAP + 5, GAP + 5), &Rgb([200, 30, 30]));
        assert_eq!(
            sheet.get_pixel(GAP + 150 + GAP + 5, GAP + 5),
            &Rgb([30, 200, 30])
        );
        // The wrapped tile is centred in the second row.
        let x2 = GAP + (600 + 2 * GAP - 150) / 2;
        let y2 = GAP + th + band + GAP;
        assert_eq!(sheet.get_pixel(x2 + 5, y2 + 5), &Rgb([90, 90, 90]));
        // Each label band holds dark text pixels, and only within its tile's width.
        let dark_in = |x0: u32, x1: u32, y0: u32| {
            (y0..y0 + band)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| sheet.get_pixel(x, y).0[0] < 100)
                .count()
        };
        assert!(
            dark_in(GAP, GAP + 150, GAP + th) > 20,
            "no label under tile 1"
        );
        assert!(dark_in(x2, x2 + 150, y2 + th) > 20, "no label under tile 4");
        assert_eq!(dark_in(0, x2, y2 + th), 0, "the long label spills left");
        Ok(())
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let empty = contact_sheet(&[], 100);
        assert_eq!(empty.dimensions(), (2 * GAP, GAP));
        let odd = contact_sheet(
            &[
                ("empty".into(), RgbImage::new(0, 0)),
                ("wide".into(), solid(10_000, 1, [0, 0, 0])),
                (String::new(), solid(1, 1, [0, 0, 0])),
            ],
            0,
        );
        assert!(odd.width() > 0 && odd.height() > 0);
    }
}
