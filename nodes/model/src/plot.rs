//! PNG plots people would rather look at than read: training curves, confusion matrices,
//! scores with their intervals, scene graphs.

use std::path::Path;
use std::sync::OnceLock;

use manigraph_core::{ClassId, RelationId, RelationSet, SceneGraph, SceneObject, Schema};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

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

/// One row of an interval plot: a score and its interval.
pub struct IntervalRow<'a> {
    pub name: &'a str,
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

/// Scores with their intervals, one row each (top first), and dashed vertical lines at the
/// goals: where a goal lies against an interval is seen at a glance.
pub fn intervals(
    path: &Path,
    title: &str,
    x_label: &str,
    rows: &[IntervalRow],
    goals: &[(&str, f64)],
) -> Result<()> {
    ensure_font()?;
    let height = 120 + 48 * rows.len().max(1) as u32;
    let root = BitMapBackend::new(path, (960, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let values = rows
        .iter()
        .flat_map(|r| [r.low, r.high, r.value])
        .chain(goals.iter().map(|g| g.1))
        .filter(|v| v.is_finite());
    let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (min, max) = if min.is_finite() {
        (min, max)
    } else {
        (0.0, 1.0)
    };
    let pad = 0.05 * (max - min).max(0.02);
    let n = rows.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .build_cartesian_2d((min - pad)..(max + pad), -0.5f64..n)
        .map_err(|e| plot_error(path, e))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_y_axis()
        .x_desc(x_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_error(path, e))?;
    for (name, goal) in goals {
        let dashes: Vec<PathElement<(f64, f64)>> = (0..(4.0 * n) as usize)
            .map(|k| {
                let y = -0.5 + k as f64 * 0.25;
                PathElement::new(vec![(*goal, y), (*goal, y + 0.15)], RED.stroke_width(2))
            })
            .collect();
        chart.draw_series(dashes).map_err(|e| plot_error(path, e))?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("goal {name}"),
                (*goal, n - 0.25),
                ("sans-serif", 14).into_font().color(&RED),
            )))
            .map_err(|e| plot_error(path, e))?;
    }
    for (k, row) in rows.iter().enumerate() {
        // The first row at the top.
        let y = n - 1.0 - k as f64;
        chart
            .draw_series([
                PathElement::new(vec![(row.low, y), (row.high, y)], BLUE.stroke_width(3)),
                PathElement::new(
                    vec![(row.low, y - 0.1), (row.low, y + 0.1)],
                    BLUE.stroke_width(2),
                ),
                PathElement::new(
                    vec![(row.high, y - 0.1), (row.high, y + 0.1)],
                    BLUE.stroke_width(2),
                ),
            ])
            .map_err(|e| plot_error(path, e))?;
        chart
            .draw_series(std::iter::once(Circle::new(
                (row.value, y),
                5,
                BLACK.filled(),
            )))
            .map_err(|e| plot_error(path, e))?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!(
                    "{} {:.3} ({:.3}-{:.3})",
                    row.name, row.value, row.low, row.high
                ),
                (min - pad * 0.8, y + 0.38),
                ("sans-serif", 14),
            )))
            .map_err(|e| plot_error(path, e))?;
    }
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
    // About 10 px per character at 20 px: long titles (an ensemble's data description)
    // wrap onto a second line above the matrix instead of running off the image.
    let title_chars = (size.0 as usize).saturating_sub(20) / 10;
    for (line, words) in wrap_words(title, title_chars, 2).iter().enumerate() {
        root.draw(&text(words, 10, 8 + 24 * line as i32, 20))
            .map_err(|e| plot_error(path, e))?;
    }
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

/// `text` broken at spaces into at most `max_lines` lines of at most `max_chars` characters
/// (a longer word stands alone); what does not fit ends the last line with "...".
fn wrap_words(text: &str, max_chars: usize, max_lines: usize) -> Vec<String> {
    let max_chars = max_chars.max(4);
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        let fits = lines
            .last()
            .is_some_and(|line| line.chars().count() + 1 + word.chars().count() <= max_chars);
        if fits {
            if let Some(line) = lines.last_mut() {
                line.push(' ');
                line.push_str(word);
            }
        } else if lines.len() < max_lines {
            lines.push(word.to_owned());
        } else {
            if let Some(last) = lines.last_mut() {
                let kept: String = last.chars().take(max_chars - 3).collect();
                *last = format!("{kept}...");
            }
            break;
        }
    }
    lines
}

/// Where the parts of a scene-graph picture go: one column per step; every object keeps
/// one place on a ring in all columns (so the temporal edges need no lines, and every
/// contact is a visible chord), its label outside the ring; the legend below.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphLayout {
    pub width: u32,
    pub height: u32,
    /// Centre of each node, in the graph's object order.
    pub positions: Vec<(i32, i32)>,
    /// Label of each node: the class, and the instance id where it is not just the class.
    pub labels: Vec<String>,
    /// Per step, the places of the objects the window has but that step lacks.
    pub absent: Vec<Vec<(i32, i32)>>,
    pub node_radius: i32,
    /// Width of one step's column.
    pub step_width: i32,
    /// Centre of each step's ring (steps wrap into rows of `columns`), and its radius.
    pub centres: Vec<(i32, i32)>,
    pub ring: i32,
    /// Where each legend entry starts (the drawn relations, then the absent marker).
    pub legend: Vec<(i32, i32)>,
}

/// What a scene-graph picture shows besides the graph.
#[derive(Debug, Clone, Copy)]
pub struct GraphPicture<'a> {
    pub title: &'a str,
    /// Relation types drawn as lines, in legend order.
    pub drawn: &'a [RelationId],
    /// Each step's header (empty: "step k: frame f").
    pub step_headers: &'a [String],
    /// A line under each step's header (e.g. the action predicted there), with its colour;
    /// steps past the end get none.
    pub step_captions: &'a [(String, RGBColor)],
    /// Steps per row (0: all in one row).
    pub columns: usize,
}

const CIRCLE_TOP: i32 = 60;
const NODE_RADIUS: i32 = 20;
/// Width of one character of the 13-14 px labels, roughly (DejaVu Sans).
const CHAR_WIDTH: i32 = 8;
const LEGEND_ROW: i32 = 24;

fn node_label(object: &SceneObject, schema: &Schema) -> String {
    let class = schema
        .objects
        .name(usize::from(object.class))
        .unwrap_or("?");
    // "cup_0" for a Cup says nothing more; MANIAC's segment numbers do.
    if object
        .instance
        .to_lowercase()
        .starts_with(&class.to_lowercase())
    {
        class.to_owned()
    } else {
        format!("{class} ({})", object.instance)
    }
}

/// The legend's entry names: the drawn relations, then the absent marker.
fn legend_names(schema: &Schema, drawn: &[RelationId]) -> Vec<String> {
    drawn
        .iter()
        .map(|&t| {
            schema
                .relations
                .name(usize::from(t))
                .unwrap_or("?")
                .to_owned()
        })
        .chain(std::iter::once("not in this step".to_owned()))
        .collect()
}

/// The layout of `graph` with lines for the relations `drawn`: steps left to right, in rows
/// of `columns` (0: one row); the window's objects (instances, in order of first
/// appearance) clockwise from the top of each step's ring, which grows with their number so
/// neighbours never touch; columns wide enough for the longest label on either side.
pub fn scene_graph_layout(
    graph: &SceneGraph,
    schema: &Schema,
    drawn: &[RelationId],
    columns: usize,
) -> GraphLayout {
    let steps = graph.frames.len().max(1);
    let mut instances: Vec<&str> = Vec::new();
    for o in &graph.objects {
        if !instances.contains(&o.instance.as_str()) {
            instances.push(&o.instance);
        }
    }
    let labels: Vec<String> = graph
        .objects
        .iter()
        .map(|o| node_label(o, schema))
        .collect();
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as i32;
    let label_room = (NODE_RADIUS + 10 + longest * CHAR_WIDTH).max(60);
    let n = instances.len().max(1);
    // About three node radii of arc per object.
    let ring = ((n as f64 * 3.2 * NODE_RADIUS as f64) / std::f64::consts::TAU)
        .ceil()
        .max(70.0) as i32;
    let step_width = 2 * (ring + label_room);
    let columns = if columns == 0 {
        steps
    } else {
        columns.min(steps)
    };
    // Header and caption above the ring, labels below it.
    let row_height = 2 * (ring + NODE_RADIUS) + 90;
    let centres: Vec<(i32, i32)> = (0..steps)
        .map(|step| {
            let (row, column) = ((step / columns) as i32, (step % columns) as i32);
            (
                step_width / 2 + column * step_width,
                CIRCLE_TOP + row * row_height + 45 + ring + NODE_RADIUS,
            )
        })
        .collect();
    let place = |step: usize, slot: usize| {
        let angle = std::f64::consts::TAU * slot as f64 / n as f64;
        let radius = if n == 1 { 0.0 } else { ring as f64 };
        let (x, y) = centres[step];
        (
            x + (radius * angle.sin()).round() as i32,
            y - (radius * angle.cos()).round() as i32,
        )
    };
    let slot_of = |o: &SceneObject| {
        instances
            .iter()
            .position(|i| *i == o.instance)
            .unwrap_or_default()
    };
    let step_of = |o: &SceneObject| (o.step as usize).min(steps - 1);
    let positions = graph
        .objects
        .iter()
        .map(|o| place(step_of(o), slot_of(o)))
        .collect();
    let absent = (0..steps)
        .map(|step| {
            (0..instances.len())
                .filter(|&slot| {
                    !graph
                        .objects
                        .iter()
                        .any(|o| step_of(o) == step && slot_of(o) == slot)
                })
                .map(|slot| place(step, slot))
                .collect()
        })
        .collect();
    // The legend fills rows as wide as the picture.
    let width = step_width * columns as i32;
    let rows = steps.div_ceil(columns) as i32;
    let legend_top = CIRCLE_TOP + rows * row_height + 10;
    let (mut x, mut y) = (10, legend_top);
    let mut legend = Vec::new();
    for name in legend_names(schema, drawn) {
        let entry = 46 + CHAR_WIDTH * name.chars().count() as i32;
        if x > 10 && x + entry > width {
            (x, y) = (10, y + LEGEND_ROW);
        }
        legend.push((x, y));
        x += entry;
    }
    GraphLayout {
        width: width as u32,
        height: (y + LEGEND_ROW + 30) as u32,
        positions,
        labels,
        absent,
        node_radius: NODE_RADIUS,
        step_width,
        centres,
        ring,
        legend,
    }
}

/// Fill colour of an object class (a fixed palette of 20, cycled by class id: MANIAC's 21
/// classes share one pair only).
pub fn class_colour(class: ClassId) -> RGBColor {
    const PALETTE: [RGBColor; 20] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(174, 199, 232),
        RGBColor(255, 187, 120),
        RGBColor(152, 223, 138),
        RGBColor(255, 152, 150),
        RGBColor(197, 176, 213),
        RGBColor(196, 156, 148),
        RGBColor(247, 182, 210),
        RGBColor(199, 199, 199),
        RGBColor(219, 219, 141),
        RGBColor(158, 218, 229),
    ];
    PALETTE[usize::from(class) % PALETTE.len()]
}

/// Line colour of the `k`-th drawn relation type (the first is the contact red; the
/// palette repeats after twelve).
pub fn relation_colour(k: usize) -> RGBColor {
    const PALETTE: [RGBColor; 12] = [
        RGBColor(200, 30, 30),
        RGBColor(30, 90, 200),
        RGBColor(20, 140, 60),
        RGBColor(160, 60, 160),
        RGBColor(230, 140, 0),
        RGBColor(90, 90, 90),
        RGBColor(0, 170, 170),
        RGBColor(140, 90, 40),
        RGBColor(240, 100, 170),
        RGBColor(120, 160, 0),
        RGBColor(60, 40, 140),
        RGBColor(250, 200, 0),
    ];
    PALETTE[k % PALETTE.len()]
}

/// Outline of an object's place in a step that lacks it.
pub const ABSENT_COLOUR: RGBColor = RGBColor(185, 185, 185);

/// Draws `graph` onto `root` (sized as [`scene_graph_layout`] says): nodes in their class
/// colour with the class name, a line per object pair in one step that has one of `drawn`
/// (in that relation's colour); an object keeps its place in every step (a grey outline
/// where a step lacks it), which stands for the temporal edges. Pairs without a drawn
/// relation ("no connection" in MANIAC) get no line; a pair with several takes the colour
/// of the first in `drawn`.
pub fn draw_scene_graph<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    graph: &SceneGraph,
    schema: &Schema,
    picture: &GraphPicture,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let drawn = picture.drawn;
    let layout = scene_graph_layout(graph, schema, drawn, picture.columns);
    root.fill(&WHITE)?;
    let font = |px: i32| ("sans-serif", px).into_font();
    let centred = |s: String, (x, y): (i32, i32), px: i32, colour: RGBColor| {
        Text::new(
            s,
            (x, y),
            font(px)
                .color(&colour)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        )
    };
    root.draw(&Text::new(picture.title.to_owned(), (10, 10), font(18)))?;
    let ring_top = |step: usize| {
        let (x, y) = layout.centres[step];
        (x, y - layout.ring - layout.node_radius)
    };
    for (step, frame) in graph.frames.iter().enumerate() {
        let (x, top) = ring_top(step);
        let header = picture
            .step_headers
            .get(step)
            .cloned()
            .unwrap_or_else(|| format!("step {step}: frame {frame}"));
        root.draw(&centred(header, (x, top - 62), 14, BLACK))?;
        if let Some((caption, colour)) = picture.step_captions.get(step) {
            root.draw(&centred(caption.clone(), (x, top - 44), 14, *colour))?;
        }
    }
    let position = |i: usize| layout.positions[i];
    for &(x, y) in layout.absent.iter().flatten() {
        root.draw(&Circle::new(
            (x, y),
            layout.node_radius,
            ABSENT_COLOUR.stroke_width(1),
        ))?;
    }
    for r in &graph.relations {
        let (a, b) = (&graph.objects[r.source], &graph.objects[r.target]);
        // Each unordered pair once: the reverse edge carries the same symmetric relations
        // or the mirrored ones; the first drawn type decides the colour.
        if a.step != b.step || r.source > r.target {
            continue;
        }
        let reverse = graph
            .relations
            .iter()
            .find(|x| x.source == r.target && x.target == r.source)
            .map_or(RelationSet::default(), |x| x.types);
        if let Some(k) = drawn
            .iter()
            .position(|&t| r.types.contains(t) || reverse.contains(t))
        {
            root.draw(&PathElement::new(
                vec![position(r.source), position(r.target)],
                relation_colour(k).stroke_width(4),
            ))?;
        }
    }
    for (i, o) in graph.objects.iter().enumerate() {
        let (x, y) = position(i);
        root.draw(&Circle::new(
            (x, y),
            layout.node_radius,
            class_colour(o.class).filled(),
        ))?;
        root.draw(&Circle::new(
            (x, y),
            layout.node_radius,
            BLACK.stroke_width(1),
        ))?;
        // The label outside the ring, on the line from the ring's centre through the node.
        let (centre_x, centre_y) = layout.centres[(o.step as usize).min(layout.centres.len() - 1)];
        let (dx, dy) = ((x - centre_x) as f64, (y - centre_y) as f64);
        let length = dx.hypot(dy).max(1.0);
        let (ux, uy) = if dx == 0.0 && dy == 0.0 {
            (0.0, 1.0)
        } else {
            (dx / length, dy / length)
        };
        let reach = (layout.node_radius + 6) as f64;
        let anchor = (
            x + (ux * reach).round() as i32,
            y + (uy * reach).round() as i32,
        );
        let horizontal = if ux > 0.3 {
            HPos::Left
        } else if ux < -0.3 {
            HPos::Right
        } else {
            HPos::Center
        };
        let vertical = if uy > 0.3 {
            VPos::Top
        } else if uy < -0.3 {
            VPos::Bottom
        } else {
            VPos::Center
        };
        let label = layout.labels[i].clone();
        root.draw(&Text::new(
            label,
            anchor,
            font(13).color(&BLACK).pos(Pos::new(horizontal, vertical)),
        ))?;
    }
    let names = legend_names(schema, drawn);
    for (k, (name, &(x, y))) in names.iter().zip(&layout.legend).enumerate() {
        if k < drawn.len() {
            root.draw(&PathElement::new(
                vec![(x, y + 8), (x + 30, y + 8)],
                relation_colour(k).stroke_width(4),
            ))?;
        } else {
            root.draw(&Circle::new(
                (x + 15, y + 8),
                8,
                ABSENT_COLOUR.stroke_width(1),
            ))?;
        }
        root.draw(&Text::new(name.clone(), (x + 36, y), font(14)))?;
    }
    let last_row = layout.legend.last().map_or(0, |p| p.1);
    root.draw(&Text::new(
        "An object keeps its place in every step; no line: none of these relations.".to_owned(),
        (10, last_row + LEGEND_ROW),
        font(12).color(&RGBColor(110, 110, 110)),
    ))?;
    Ok(())
}

/// [`draw_scene_graph`] into a PNG file.
pub fn scene_graph_png(
    path: &Path,
    graph: &SceneGraph,
    schema: &Schema,
    picture: &GraphPicture,
) -> Result<()> {
    ensure_font()?;
    let layout = scene_graph_layout(graph, schema, picture.drawn, picture.columns);
    let root = BitMapBackend::new(path, (layout.width, layout.height)).into_drawing_area();
    draw_scene_graph(&root, graph, schema, picture).map_err(|e| plot_error(path, e))?;
    root.present().map_err(|e| plot_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two steps: Hand, Cup, Box, then Hand and Cup (the box left the view); the hand
    /// touches the cup in step 0 only; every pair of a step is related (MANIAC's complete
    /// keyframe graphs), and the temporal edges link each object to itself in step 1.
    fn two_steps(schema: &Schema) -> SceneGraph {
        let touching = schema.relation_id("touching").expect("touching");
        let unrelated = schema.relation_id("noconnection").expect("noconnection");
        let mut graph = SceneGraph::new("demo", 10);
        graph.frames.push(20);
        for (step, classes) in [(0, &["Hand", "Cup", "Box"][..]), (1, &["Hand", "Cup"][..])] {
            for class in classes {
                let mut o =
                    SceneObject::new(class.to_lowercase(), schema.class_id(class).expect("class"));
                o.step = step;
                graph.objects.push(o);
            }
        }
        graph.add_symmetric_relation(0, 1, RelationSet::single(touching));
        graph.add_symmetric_relation(0, 2, RelationSet::single(unrelated));
        graph.add_symmetric_relation(1, 2, RelationSet::single(unrelated));
        graph.add_symmetric_relation(3, 4, RelationSet::single(unrelated));
        for k in 0..2 {
            graph.add_symmetric_relation(k, k + 3, RelationSet::single(schema.temporal_relation));
        }
        graph.relations.sort_by_key(|r| (r.source, r.target));
        graph
    }

    #[test]
    fn long_titles_wrap_at_spaces_and_end_with_dots_when_cut() {
        assert_eq!(wrap_words("short title", 20, 2), vec!["short title"]);
        assert_eq!(
            wrap_words("ensemble of 12 models, split Test", 16, 2),
            vec!["ensemble of 12", "models, split..."]
        );
        assert_eq!(wrap_words("one two three", 8, 2), vec!["one two", "three"]);
        assert!(wrap_words("", 10, 2).is_empty());
    }

    #[test]
    fn the_layout_puts_each_step_in_its_column_with_distinct_nodes() {
        let schema = Schema::maniac().expect("schema");
        let graph = two_steps(&schema);
        let touching = schema.relation_id("touching").expect("touching");
        let layout = scene_graph_layout(&graph, &schema, &[touching], 0);
        assert_eq!(layout.labels, ["Hand", "Cup", "Box", "Hand", "Cup"]);
        let step_width = layout.step_width;
        assert_eq!(layout.width, 2 * step_width as u32);
        for (o, &(x, y)) in graph.objects.iter().zip(&layout.positions) {
            let column = o.step as i32 * step_width;
            assert!((column..column + step_width).contains(&x), "{x}");
            assert!((0..layout.height as i32).contains(&y), "{y}");
        }
        for (i, a) in layout.positions.iter().enumerate() {
            for b in &layout.positions[i + 1..] {
                let d2 = (a.0 - b.0).pow(2) + (a.1 - b.1).pow(2);
                assert!(d2 > (2 * layout.node_radius).pow(2), "{a:?} {b:?} overlap");
            }
        }
        // Each object keeps its place one column to the right; the box's place in step 1
        // is marked absent.
        for k in 0..2 {
            let (a, b) = (layout.positions[k], layout.positions[k + 3]);
            assert_eq!((b.0 - a.0, b.1), (step_width, a.1));
        }
        let box_place = layout.positions[2];
        assert_eq!(
            layout.absent,
            vec![vec![], vec![(box_place.0 + step_width, box_place.1)]]
        );
    }

    #[test]
    fn the_picture_shows_the_contacts_and_leaves_unrelated_pairs_blank() {
        ensure_font().expect("font (fonts-dejavu-core)");
        let schema = Schema::maniac().expect("schema");
        let graph = two_steps(&schema);
        let touching = schema.relation_id("touching").expect("touching");
        let layout = scene_graph_layout(&graph, &schema, &[touching], 0);
        let (w, h) = (layout.width, layout.height);
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            let picture = GraphPicture {
                title: "demo",
                drawn: &[touching],
                step_headers: &[],
                step_captions: &[],
                columns: 0,
            };
            draw_scene_graph(&root, &graph, &schema, &picture).expect("draw");
            root.present().expect("present");
        }
        let at = |(x, y): (i32, i32)| {
            let i = ((y as u32 * w + x as u32) * 3) as usize;
            RGBColor(pixels[i], pixels[i + 1], pixels[i + 2])
        };
        let middle = |a: usize, b: usize| {
            let (p, q) = (layout.positions[a], layout.positions[b]);
            ((p.0 + q.0) / 2, (p.1 + q.1) / 2)
        };
        // Nodes in their class colour.
        for (i, o) in graph.objects.iter().enumerate() {
            assert_eq!(at(layout.positions[i]), class_colour(o.class), "node {i}");
        }
        // Hand - cup touching in step 0: a contact line; not in step 1.
        assert_eq!(at(middle(0, 1)), relation_colour(0));
        assert_eq!(at(middle(3, 4)), WHITE);
        // No connection: no line.
        assert_eq!(at(middle(1, 2)), WHITE);
        // The box's empty place in step 1: a grey outline at its top.
        let (x, y) = layout.absent[1][0];
        assert_eq!(at((x, y - layout.node_radius)), ABSENT_COLOUR);
    }
}
