//! PNG plots people would rather look at than read: training curves, confusion matrices.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

use crate::error::{ModelError, Result};

/// Fonts searched for text (Debian's fonts-dejavu-core; scripts/setup.sh installs it).
const FONT_CANDIDATES: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let path = FONT_CANDIDATES
                .iter()
                .find(|p| Path::new(p).exists())
                .ok_or_else(|| format!("no font found (tried {FONT_CANDIDATES:?}; apt-get install fonts-dejavu-core)"))?;
            let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
            // The font registry wants 'static bytes; the font lives for the whole process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{path}: not a usable font"))
        })
        .clone()
        .map_err(ModelError::Invalid)
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> ModelError {
    ModelError::Invalid(format!("{}: cannot draw: {e}", path.display()))
}

/// A named line on the training-curve plot.
pub struct Series<'a> {
    pub name: &'a str,
    pub values: &'a [f64],
}

/// Loss curves (left axis) and validation scores (right axis) over epochs.
pub fn training_curves(
    path: &Path,
    title: &str,
    losses: &[Series],
    scores: &[Series],
) -> Result<()> {
    ensure_font()?;
    let root = BitMapBackend::new(path, (960, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let epochs = losses
        .iter()
        .chain(scores)
        .map(|s| s.values.len())
        .max()
        .unwrap_or(1)
        .max(2);
    let max_loss = losses
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(1f64..epochs as f64, 0f64..max_loss * 1.05)
        .map_err(|e| plot_error(path, e))?
        .set_secondary_coord(1f64..epochs as f64, 0f64..1f64);
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("loss")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_error(path, e))?;
    chart
        .configure_secondary_axes()
        .y_desc("validation score")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_error(path, e))?;
    let palette = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    // Epoch numbers start at 1.
    let line = |s: &Series, color: RGBColor| {
        let points: Vec<(f64, f64)> = s
            .values
            .iter()
            .enumerate()
            .map(|(i, v)| ((i + 1) as f64, *v))
            .collect();
        LineSeries::new(points, color.stroke_width(2))
    };
    for (k, s) in losses.iter().enumerate() {
        let color = palette[k % palette.len()];
        chart
            .draw_series(line(s, color))
            .map_err(|e| plot_error(path, e))?
            .label(s.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    for (k, s) in scores.iter().enumerate() {
        let color = palette[(k + losses.len()) % palette.len()];
        chart
            .draw_secondary_series(line(s, color))
            .map_err(|e| plot_error(path, e))?
            .label(s.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_error(path, e))?;
    root.present().map_err(|e| plot_error(path, e))
}

/// Confusion matrix (rows: truth, columns: prediction), cells shaded by row share.
pub fn confusion_matrix(
    path: &Path,
    title: &str,
    labels: &[String],
    confusion: &[Vec<usize>],
) -> Result<()> {
    ensure_font()?;
    let k = labels.len().max(1);
    let cell = 60i32;
    let (left, top) = (150i32, 60i32);
    let size = (
        left as u32 + cell as u32 * k as u32 + 20,
        top as u32 + cell as u32 * k as u32 + 130,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let text = |s: &str, x: i32, y: i32, px: i32| {
        Text::new(s.to_owned(), (x, y), ("sans-serif", px).into_font())
    };
    root.draw(&text(title, 10, 10, 20))
        .map_err(|e| plot_error(path, e))?;
    for (i, row) in confusion.iter().enumerate() {
        let total: usize = row.iter().sum();
        for (j, &count) in row.iter().enumerate() {
            let share = if total > 0 {
                count as f64 / total as f64
            } else {
                0.0
            };
            let shade = (255.0 * (1.0 - share)) as u8;
            let (x, y) = (left + j as i32 * cell, top + i as i32 * cell);
            root.draw(&Rectangle::new(
                [(x, y), (x + cell, y + cell)],
                RGBColor(shade, shade, 255).filled(),
            ))
            .map_err(|e| plot_error(path, e))?;
            root.draw(&Rectangle::new(
                [(x, y), (x + cell, y + cell)],
                BLACK.stroke_width(1),
            ))
            .map_err(|e| plot_error(path, e))?;
            root.draw(&text(&count.to_string(), x + 18, y + 22, 16))
                .map_err(|e| plot_error(path, e))?;
        }
    }
    for (i, name) in labels.iter().enumerate() {
        root.draw(&text(name, 8, top + i as i32 * cell + 22, 14))
            .map_err(|e| plot_error(path, e))?;
        let x = left + i as i32 * cell + 4;
        let y = top + k as i32 * cell + 8;
        root.draw(&Text::new(
            name.clone(),
            (x, y),
            ("sans-serif", 14)
                .into_font()
                .transform(FontTransform::Rotate90),
        ))
        .map_err(|e| plot_error(path, e))?;
    }
    root.draw(&text(
        "rows: truth, columns: prediction",
        left,
        top + k as i32 * cell + 105,
        14,
    ))
    .map_err(|e| plot_error(path, e))?;
    root.present().map_err(|e| plot_error(path, e))
}
