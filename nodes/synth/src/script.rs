//! Scripted demonstrations of the eight MANIAC actions. A hand proxy (a palm-down cuboid)
//! moves between key poses; a grasped object follows the hand rigidly until released.
//! Positions, sizes, yaws and timings vary with the seed (same seed, same demonstration).

use manigraph_core::random::SplitMix64;
use nalgebra::Vector3;

use crate::hand_model::HandPose;
use crate::scene::{Camera, Entity, Placement, SceneState, object_model};

/// The MANIAC action labels, in the order of the MANIAC vocabulary.
pub const ACTIONS: [&str; 8] = manigraph_core::schema::MANIAC_ACTIONS;

/// The hand proxy's extents: 8 cm across, 10 cm long, 3 cm thick.
pub const HAND_SIZE: [f64; 3] = [0.08, 0.10, 0.03];
const HAND_COLOR: [u8; 3] = [224, 172, 140];
/// Gap left between surfaces in contact (well inside a 2 cm touching margin).
const CONTACT_GAP: f64 = 0.003;
/// Clearance of a hand or object carried over others (well outside the margin).
const CLEARANCE: f64 = 0.08;
/// Where the hand waits outside the camera's view (right of the table): demonstrations
/// start and end without it, as MANIAC's do (its first and last keyframes have no hand).
const OFFSTAGE_X: f64 = 0.62;
/// Seconds the scene is seen without the hand, before it enters and after it left.
const EMPTY_SCENE_S: f64 = 0.6;
/// The back row of bystander objects (table y), clear of where the action happens.
const BACK_ROW_Y: f64 = 0.30;
/// Least gap between the footprints of drawn acting objects and whatever they must not touch
/// (well outside the touching margin).
const ACTING_OBJECT_GAP: f64 = 0.04;
/// Gap between bystanders in the back row (well outside the touching margin).
const BACK_ROW_GAP: f64 = 0.05;

/// Bystander objects of each action's scene: the catalogue objects found in at least 60 %
/// (9 of 15) of that action's MANIAC demonstrations and not already acting (MANIAC's
/// object counts per action are in docs/results.md). A network trained on MANIAC has seen
/// each action among those objects.
fn bystanders(action: &str) -> &'static [&'static str] {
    match action {
        "chopping" => &["carrot", "bowl", "sausage", "plate"],
        "hiding" => &["cup", "small_box"],
        "pushing" => &["cup"],
        "put on top" => &["cup"],
        "take down" => &["bowl", "apple"],
        "uncover" => &["cup", "small_box"],
        _ => &[],
    }
}

/// Which objects stand by in a demonstration's back row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bystanders {
    /// The fixed set of each action (`bystanders`): the scene looks like its MANIAC scenes.
    #[default]
    ManiacLike,
    /// Drawn from the seed out of [`bystander_pool`]: each object of the action's pool joins
    /// with probability one half, at most [`MAX_DRAWN_BYSTANDERS`], in a drawn order. New
    /// combinations of the objects MANIAC has around the action, e.g. as extra training scenes.
    Drawn,
}

/// The most bystanders drawn into one back row.
pub const MAX_DRAWN_BYSTANDERS: usize = 4;

/// The bystanders a [`Bystanders::Drawn`] scene of `action` draws from: the catalogue
/// objects whose MANIAC class is in at least one of the action's 13 training and validation
/// demonstrations, less the objects the script acts with (one box stands for MANIAC's
/// `Box`; liquid only ever stands in a bowl). Chopping also has a knife in 3 of 13, stirring
/// a knife in 3 and a cup in 2, pushing a spoon in 1, uncover a cucumber in 1.
pub fn bystander_pool(action: &str) -> &'static [&'static str] {
    match action {
        "chopping" => &["bowl", "carrot", "plate", "bread", "sausage", "knife"],
        "cutting" => &["carrot", "plate", "bread", "bowl"],
        "hiding" => &["cup", "small_box"],
        "pushing" => &["cup", "ball", "bowl", "spoon"],
        "put on top" => &["bowl", "ball", "plate", "spoon"],
        "stirring" => &["cup", "small_box", "knife", "plate"],
        "take down" => &["bowl", "apple", "plate"],
        "uncover" => &["plate", "cup", "small_box", "cucumber"],
        _ => &[],
    }
}

/// Which objects a put on top or take down demonstration stacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StackedPair {
    /// A cup put on (or taken down from) the big box, as in many MANIAC demonstrations.
    #[default]
    CupOnBigBox,
    /// Drawn from the seed out of [`STACKED_PAIRS`], the moved object left of its base
    /// far enough that they never touch there.
    Drawn,
    /// As `Drawn`, but the moved object out of [`VARIED_MOVED_OBJECTS`] and the base out of
    /// [`VARIED_BASES`], each on a draw of its own: the hand also moves objects that MANIAC's
    /// put on tops and take downs never hold, so the contacts, not the held class, carry
    /// the action.
    Varied,
}

/// The objects a [`StackedPair::Varied`] demonstration moves: every graspable catalogue
/// object (not liquid, the big box or the cleaver), most of them held in no MANIAC training or
/// validation put on top or take down (a spoon, a ball, the food, a knife, a plate).
pub const VARIED_MOVED_OBJECTS: [&str; 12] = [
    "cup",
    "bowl",
    "small_box",
    "apple",
    "ball",
    "spoon",
    "carrot",
    "sausage",
    "bread",
    "cucumber",
    "knife",
    "plate",
];

/// The bases of a [`StackedPair::Varied`] demonstration: the catalogue objects wide enough
/// to carry another (MANIAC stacks on a box, a cup and a bowl; a plate added).
pub const VARIED_BASES: [&str; 4] = ["big_box", "cup", "bowl", "plate"];

/// The (moved, base) pairs of MANIAC's training and validation put on top and take down
/// demonstrations, as catalogue objects (the hand holds the first, which ends on or leaves
/// the second; both boxes are MANIAC's `Box`): a cup on a box (Take_Down_01-02), a bowl on a
/// box (Put_on_Top_01, 07, 10-12), a box on a box (Take_Down_03, 09), a cup on a cup
/// (Put_on_Top_02, 04), a bowl on a cup (Put_on_Top_03), an apple on a cup (Take_Down_10), a
/// cup in a bowl (Take_Down_04-06, 11-12, Put_on_Top_13), a bowl in a bowl (Take_Down_07-08)
/// and an apple in a bowl (Take_Down_13). Both actions draw from all of them: one is the
/// other played backwards.
pub const STACKED_PAIRS: [(&str, &str); 9] = [
    ("cup", "big_box"),
    ("bowl", "big_box"),
    ("small_box", "big_box"),
    ("cup", "cup"),
    ("bowl", "cup"),
    ("apple", "cup"),
    ("cup", "bowl"),
    ("bowl", "bowl"),
    ("apple", "bowl"),
];

/// Which object a pushing demonstration's hand slides along the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PushedObject {
    /// The small box (the script's first scene).
    #[default]
    SmallBox,
    /// Drawn from the seed out of [`PUSHED_OBJECTS`].
    Drawn,
    /// Drawn from the seed out of [`VARIED_PUSHED_OBJECTS`], most of them pushed in no
    /// MANIAC training or validation demonstration.
    Varied,
}

/// The objects a [`PushedObject::Varied`] demonstration pushes: the catalogue objects that
/// stand on the table by themselves (not the tools, liquid or the standing spoon).
pub const VARIED_PUSHED_OBJECTS: [&str; 11] = [
    "small_box",
    "big_box",
    "ball",
    "cup",
    "bowl",
    "apple",
    "plate",
    "bread",
    "carrot",
    "sausage",
    "cucumber",
];

/// The objects the hand pushes in MANIAC's training and validation pushing demonstrations,
/// as catalogue objects: a box (Pushing_01, 02, 08, 13; either box is MANIAC's `Box`), a
/// ball (Pushing_04), a cup (Pushing_06, 10, 12) and a bowl (Pushing_11).
pub const PUSHED_OBJECTS: [&str; 5] = ["small_box", "big_box", "ball", "cup", "bowl"];

/// How an uncover demonstration's hand lifts the bowl off the apple.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CoverLift {
    /// Straight up: the apple comes into view only once the bowl is clear of it (about 8
    /// cm up), when they no longer touch.
    #[default]
    Straight,
    /// First up and aside, [`SIDEWAYS_LIFT`], then on up: the apple comes into view beside
    /// the bowl's rim while the two still touch, as MANIAC's uncovered objects do (in 12 of
    /// its 13 training and validation uncover demonstrations the object comes into view
    /// touching the held cover; `scripts/maniac_separation_ages.py --near-held`).
    Sideways,
}

/// How a hiding demonstration's hand brings the bowl down over the ball.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CoverDrop {
    /// Straight down from above: the ball is covered as the bowl reaches it, so it goes out
    /// of view without being seen touching the held bowl (in a frame or two at most).
    #[default]
    Straight,
    /// Down beside the ball to [`SIDEWAYS_LIFT`]'s height, then slid over it, then down: the
    /// ball is seen touching the held bowl before the bowl covers it, as MANIAC's hidden
    /// objects are (in all 13 of its training and validation hiding demonstrations an object
    /// touching the held cover goes out of view in the next keyframe;
    /// `scripts/maniac_separation_ages.py --near-held`).
    Sideways,
}

/// The first leg of a sideways cover lift: (aside, up) in metres. Aside by more than the
/// bowl overhangs the apple (4.25 cm), up by less than the apple's height (5.5 cm), so the
/// apple shows past the rim while the two boxes still overlap.
pub const SIDEWAYS_LIFT: (f64, f64) = (0.07, 0.03);

/// How far hiding and uncover lift the bowl before carrying it (metres).
const BOWL_LIFT_HEIGHT: f64 = 0.12;

/// What a demonstration's scene holds beyond the seed's jitters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SceneChoice {
    pub bystanders: Bystanders,
    pub stacked_pair: StackedPair,
    pub pushed_object: PushedObject,
    pub cover_lift: CoverLift,
    pub cover_drop: CoverDrop,
}

/// The object a pushing demonstration slides, as `choice` says.
fn pushed_object(choice: PushedObject, seed: u64) -> &'static str {
    match choice {
        PushedObject::SmallBox => "small_box",
        PushedObject::Drawn => drawn_one(&PUSHED_OBJECTS, seed, 0x9D5E_D0B1),
        PushedObject::Varied => drawn_one(&VARIED_PUSHED_OBJECTS, seed, 0x9D5E_D0B2),
    }
}

/// `y` for an object `model` on the table, moved forward (if it must be) so that its
/// footprint stays clear of the back row of `bystanders` whatever its yaw.
fn clear_of_back_row(bystanders: &[(Entity, Placement)], y: f64, model: &str) -> f64 {
    let row_front = bystanders
        .iter()
        .map(|(e, p)| p.position[1] - footprint_radius(&e.class_name))
        .fold(f64::INFINITY, f64::min);
    y.min(row_front - footprint_radius(model) - ACTING_OBJECT_GAP)
}

/// The (moved, base) objects of a put on top or take down demonstration, as `choice` says.
fn stacked_pair(choice: StackedPair, seed: u64) -> (&'static str, &'static str) {
    match choice {
        StackedPair::CupOnBigBox => ("cup", "big_box"),
        StackedPair::Drawn => drawn_one(&STACKED_PAIRS, seed, 0x57AC_4ED0),
        StackedPair::Varied => (
            drawn_one(&VARIED_MOVED_OBJECTS, seed, 0x57AC_4ED1),
            drawn_one(&VARIED_BASES, seed, 0x57AC_4ED2),
        ),
    }
}

/// One of `items`, drawn from `seed` on a stream of its own (`stream`), so the draw does not
/// shift the script's other jitters.
fn drawn_one<T: Copy>(items: &[T], seed: u64, stream: u64) -> T {
    let mut rng = SeededRandom::new(seed ^ stream);
    items[(rng.next_u64() % items.len() as u64) as usize]
}

/// Half the diagonal of an object's footprint: no yaw takes it further from its centre.
fn footprint_radius(model: &str) -> f64 {
    let [x, y, _] = model_size(model);
    x.hypot(y) / 2.0
}

/// The bystanders of one demonstration of `action`, as `choice` says.
fn bystander_names(action: &str, choice: Bystanders, seed: u64) -> Vec<&'static str> {
    match choice {
        Bystanders::ManiacLike => bystanders(action).to_vec(),
        Bystanders::Drawn => {
            // A stream of its own, so the draw does not shift the script's other jitters.
            let mut rng = SeededRandom::new(seed ^ 0xB75A_4DE2);
            let mut pool = bystander_pool(action).to_vec();
            // Fisher-Yates: the drawn order is the order along the row.
            for i in (1..pool.len()).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                pool.swap(i, j);
            }
            pool.into_iter()
                .filter(|_| rng.unit() < 0.5)
                .take(MAX_DRAWN_BYSTANDERS)
                .collect()
        }
    }
}

/// The bystanders `names`, side by side along the back row, centred, each yawed a little.
fn back_row(names: &[&str], rng: &mut SeededRandom) -> Vec<(Entity, Placement)> {
    let widths: Vec<f64> = names.iter().map(|n| model_size(n)[0]).collect();
    let total = widths.iter().sum::<f64>() + BACK_ROW_GAP * names.len().saturating_sub(1) as f64;
    let mut x = -total / 2.0 + rng.jitter(0.02);
    let y = BACK_ROW_Y + rng.jitter(0.01);
    names
        .iter()
        .zip(&widths)
        .map(|(name, width)| {
            let centre = x + width / 2.0;
            x += width + BACK_ROW_GAP;
            let size = model_size(name);
            (entity(name), on_table(centre, y, size, rng.jitter(0.1)))
        })
        .collect()
}

/// A scripted demonstration: entities (the hand last), their key poses, the label.
#[derive(Debug, Clone)]
pub struct Demonstration {
    pub action: String,
    pub seed: u64,
    pub recording_id: String,
    pub fps: f64,
    pub camera: Camera,
    pub entities: Vec<Entity>,
    tracks: Vec<Track>,
    frames: usize,
    /// Phases of the hand's slow finger motions (from the seed).
    hand_phases: [f64; 3],
}

impl Demonstration {
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The hand is always the last entity.
    pub fn hand_index(&self) -> usize {
        self.entities.len() - 1
    }

    /// Every entity's placement at frame `index`.
    pub fn state(&self, index: usize) -> SceneState {
        let t = index as f64 / self.fps;
        SceneState {
            placements: self.tracks.iter().map(|track| track.at(t)).collect(),
            hand_pose: Some(self.hand_pose(t)),
        }
    }

    /// The hand's articulation at `t` seconds: fingers flex, fan and the thumb swings
    /// slowly and independently (curl kept moderate so resting fingertips stay clear of
    /// the object under the palm).
    pub fn hand_pose(&self, t: f64) -> HandPose {
        let wave = |period: f64, phase: f64| (std::f64::consts::TAU * t / period + phase).sin();
        let [a, b, c] = self.hand_phases;
        HandPose {
            curl: 0.3 + 0.2 * wave(2.3, a),
            spread: 0.45 + 0.35 * wave(3.1, b),
            thumb: 0.5 + 0.35 * wave(2.7, c),
        }
    }
}

/// Piecewise-linear key poses over time (held before the first and after the last key).
#[derive(Debug, Clone, Default)]
struct Track {
    keys: Vec<(f64, Placement)>,
}

impl Track {
    fn push(&mut self, t: f64, placement: Placement) {
        self.keys.push((t, placement));
    }

    fn at(&self, t: f64) -> Placement {
        let Some(first) = self.keys.first() else {
            return Placement {
                position: [0.0; 3],
                yaw: 0.0,
            };
        };
        if t <= first.0 {
            return first.1;
        }
        for pair in self.keys.windows(2) {
            let ((t0, a), (t1, b)) = (pair[0], pair[1]);
            if t <= t1 {
                let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
                // Smooth start and stop of each motion, as a hand moves.
                let s = s * s * (3.0 - 2.0 * s);
                let lerp = |x: f64, y: f64| x + (y - x) * s;
                return Placement {
                    position: [
                        lerp(a.position[0], b.position[0]),
                        lerp(a.position[1], b.position[1]),
                        lerp(a.position[2], b.position[2]),
                    ],
                    yaw: lerp(a.yaw, b.yaw),
                };
            }
        }
        self.keys.last().map_or(first.1, |k| k.1)
    }
}

/// The project's generator (SplitMix64) with the scripts' own seed offset, so every script's
/// stream stays the one it has always been.
#[derive(Debug, Clone)]
pub struct SeededRandom(SplitMix64);

impl SeededRandom {
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed ^ 0x5DEE_CE66_D1CE_4E5B))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0.next_f64()
    }

    /// Uniform in [-half_width, half_width].
    pub fn jitter(&mut self, half_width: f64) -> f64 {
        (self.unit() * 2.0 - 1.0) * half_width
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        self.0.normal()
    }
}

/// Sequences hand motions; keeps every track keyed at the times things change.
struct Choreographer {
    t: f64,
    tempo: f64,
    entities: Vec<Entity>,
    tracks: Vec<Track>,
    current: Vec<Placement>,
    held: Option<(usize, Vector3<f64>)>,
}

impl Choreographer {
    /// The acting objects first (scripts address them by index), then the bystanders, then
    /// the hand.
    fn new(
        objects: Vec<(Entity, Placement)>,
        bystanders: &[(Entity, Placement)],
        hand_rest: [f64; 3],
        tempo: f64,
    ) -> Self {
        let mut entities = Vec::new();
        let mut current = Vec::new();
        for (mut entity, placement) in objects.into_iter().chain(bystanders.iter().cloned()) {
            // Instance ids as a detector names them: `<model>_<k>`, k counting that model.
            let k = entities
                .iter()
                .filter(|e: &&Entity| e.class_name == entity.class_name)
                .count();
            entity.instance_id = format!("{}_{k}", entity.class_name);
            entities.push(entity);
            current.push(placement);
        }
        entities.push(Entity {
            instance_id: "hand_0".into(),
            class_name: "hand".into(),
            size: HAND_SIZE,
            color: HAND_COLOR,
        });
        current.push(Placement {
            position: offstage(hand_rest),
            yaw: 0.0,
        });
        let tracks = current
            .iter()
            .map(|&p| {
                let mut track = Track::default();
                track.push(0.0, p);
                track
            })
            .collect();
        let mut choreo = Self {
            t: 0.0,
            tempo,
            entities,
            tracks,
            current,
            held: None,
        };
        choreo.wait(EMPTY_SCENE_S);
        choreo.hand_to(0.8, hand_rest, None);
        choreo
    }

    fn hand(&self) -> usize {
        self.entities.len() - 1
    }

    fn top(&self, object: usize) -> f64 {
        self.current[object].position[2] + self.entities[object].size[2] / 2.0
    }

    /// Keys every track at the current time (so nothing moves before it should).
    fn pin(&mut self) {
        for (track, placement) in self.tracks.iter_mut().zip(&self.current) {
            track.push(self.t, *placement);
        }
    }

    fn wait(&mut self, seconds: f64) {
        self.t += seconds * self.tempo;
        self.pin();
    }

    /// Moves the hand (and what it holds) to `position` in `seconds`.
    fn hand_to(&mut self, seconds: f64, position: [f64; 3], yaw: Option<f64>) {
        self.pin();
        self.t += seconds * self.tempo;
        let hand = self.hand();
        let yaw = yaw.unwrap_or(self.current[hand].yaw);
        self.current[hand] = Placement { position, yaw };
        if let Some((object, offset)) = self.held {
            let p = Vector3::from(position) - offset;
            self.current[object].position = [p.x, p.y, p.z];
        }
        self.pin();
    }

    /// The hand centre resting on top of `object`.
    fn on_top_of(&self, object: usize) -> [f64; 3] {
        let p = self.current[object].position;
        [
            p[0],
            p[1],
            self.top(object) + HAND_SIZE[2] / 2.0 + CONTACT_GAP,
        ]
    }

    fn grasp(&mut self, object: usize) {
        let hand = Vector3::from(self.current[self.hand()].position);
        let at = Vector3::from(self.current[object].position);
        self.held = Some((object, hand - at));
        self.wait(0.2);
    }

    fn release(&mut self) {
        self.held = None;
        self.wait(0.2);
    }

    /// Picks `object` up from the top and lifts it `height` above where it was.
    fn pick(&mut self, object: usize, height: f64) {
        let above = self.on_top_of(object);
        self.hand_to(1.0, [above[0], above[1], above[2] + CLEARANCE], None);
        self.hand_to(0.5, above, None);
        self.grasp(object);
        self.hand_to(0.6, [above[0], above[1], above[2] + height], None);
    }

    /// Moves the held object so its bottom is at `bottom_z` over (x, y), then releases it.
    fn place_at(&mut self, x: f64, y: f64, bottom_z: f64) {
        let Some((object, offset)) = self.held else {
            return;
        };
        let centre_z = bottom_z + self.entities[object].size[2] / 2.0;
        let hand = Vector3::new(x, y, centre_z) + offset;
        let hand_z_now = self.current[self.hand()].position[2];
        self.hand_to(
            1.0,
            [hand.x, hand.y, hand_z_now.max(hand.z + CLEARANCE)],
            None,
        );
        self.hand_to(0.6, [hand.x, hand.y, hand.z], None);
        self.release();
    }

    /// Lifts the hand clear, back to its rest pose, then out of view.
    fn retreat(&mut self, rest: [f64; 3]) {
        let p = self.current[self.hand()].position;
        self.hand_to(0.5, [p[0], p[1], p[2] + CLEARANCE], None);
        self.hand_to(0.9, rest, Some(0.0));
        self.hand_to(0.8, offstage(rest), None);
        self.wait(EMPTY_SCENE_S);
    }

    fn finish(self, action: &str, seed: u64, fps: f64, camera: Camera) -> Demonstration {
        let frames = (self.t * fps).ceil() as usize + 1;
        let mut rng = SeededRandom::new(seed ^ 0x4A4D_0F1E);
        let hand_phases = [(); 3].map(|_| rng.jitter(std::f64::consts::PI));
        Demonstration {
            action: action.into(),
            seed,
            recording_id: format!("synth_{}_{seed}", action.replace(' ', "_")),
            fps,
            camera,
            entities: self.entities,
            tracks: self.tracks,
            frames,
            hand_phases,
        }
    }
}

/// The hand's waiting place outside the view, level with its rest pose.
fn offstage(rest: [f64; 3]) -> [f64; 3] {
    [OFFSTAGE_X, rest[1], rest[2] + 0.05]
}

/// `base` varied by up to 10 % either way.
fn scaled(rng: &mut SeededRandom, base: f64) -> f64 {
    base * (1.0 + rng.jitter(0.1))
}

/// An instance of a catalogue object (its size and colour; `Choreographer::new` numbers it).
fn entity(model: &str) -> Entity {
    let m = object_model(model);
    Entity {
        instance_id: model.into(),
        class_name: model.into(),
        size: m.map_or([0.05; 3], |m| m.size),
        color: m.map_or([128; 3], |m| m.color),
    }
}

fn model_size(model: &str) -> [f64; 3] {
    object_model(model).map_or([0.05; 3], |m| m.size)
}

fn on_table(x: f64, y: f64, size: [f64; 3], yaw: f64) -> Placement {
    Placement {
        position: [x, y, size[2] / 2.0],
        yaw,
    }
}

/// The demonstration of `action` (one of [`ACTIONS`]) for `seed`, among MANIAC-like
/// bystanders; `None` for another label.
pub fn demonstration(action: &str, seed: u64, camera: Camera, fps: f64) -> Option<Demonstration> {
    demonstration_among(action, seed, camera, fps, SceneChoice::default())
}

/// As [`demonstration`], with the scene `choice` says.
pub fn demonstration_among(
    action: &str,
    seed: u64,
    camera: Camera,
    fps: f64,
    choice: SceneChoice,
) -> Option<Demonstration> {
    let mut rng = SeededRandom::new(seed.wrapping_mul(31).wrapping_add(action.len() as u64));
    // Objects have fixed dimensions (as DOPE's objects do); see `OBJECT_MODELS`.
    let tempo = scaled(&mut rng, 1.0);
    let (dx, dy) = (rng.jitter(0.02), rng.jitter(0.02));
    let yaw = rng.jitter(0.25);
    let rest = [0.20 + rng.jitter(0.02), -0.02 + rng.jitter(0.02), 0.20];
    let left = (-0.10 + dx, 0.06 + dy);
    let right = (0.08 + dx, 0.08 - dy);
    let bystanders = back_row(&bystander_names(action, choice.bystanders, seed), &mut rng);

    let mut choreo = match action {
        "chopping" | "cutting" => {
            // The tool lies well left of the food (its far end clear of the margin).
            let left = (left.0 - 0.05, left.1);
            let (class, food_class) = if action == "chopping" {
                ("cleaver", "cucumber")
            } else {
                ("knife", "cucumber")
            };
            let (tool_size, food_size) = (model_size(class), model_size(food_class));
            let mut c = Choreographer::new(
                vec![
                    (entity(class), on_table(left.0, left.1, tool_size, yaw)),
                    (
                        entity(food_class),
                        on_table(right.0, right.1, food_size, std::f64::consts::FRAC_PI_2),
                    ),
                ],
                &bystanders,
                rest,
                tempo,
            );
            let food_top = c.top(1);
            c.pick(0, 0.12);
            let strokes = if action == "chopping" { 3 } else { 2 };
            let (_, offset) = c.held?;
            let tool_bottom_to_hand = offset.z + tool_size[2] / 2.0;
            let over = |z: f64, x: f64| [x + offset.x, right.1 + offset.y, z + tool_bottom_to_hand];
            c.hand_to(1.0, over(food_top + CLEARANCE, right.0), Some(0.0));
            for _ in 0..strokes {
                if action == "chopping" {
                    c.hand_to(0.35, over(food_top + CONTACT_GAP - 0.01, right.0), None);
                    c.wait(0.2);
                    c.hand_to(0.35, over(food_top + CLEARANCE, right.0), None);
                } else {
                    c.hand_to(0.4, over(food_top + CONTACT_GAP - 0.015, right.0), None);
                    c.hand_to(0.4, over(food_top - 0.015, right.0 + 0.04), None);
                    c.hand_to(0.4, over(food_top - 0.015, right.0 - 0.04), None);
                    c.hand_to(0.4, over(food_top + CLEARANCE, right.0), None);
                }
            }
            c.place_at(left.0, left.1 - 0.03, 0.0);
            c
        }
        "hiding" | "uncover" => {
            // MANIAC's scenes: a ball is hidden under the bowl, an apple uncovered.
            let hidden = action == "uncover";
            let thing_class = if hidden { "apple" } else { "ball" };
            let (bowl_size, thing_size) = (model_size("bowl"), model_size(thing_class));
            let bowl_at = if hidden { right } else { left };
            let mut c = Choreographer::new(
                vec![
                    (
                        entity("bowl"),
                        on_table(bowl_at.0, bowl_at.1, bowl_size, yaw),
                    ),
                    (
                        entity(thing_class),
                        on_table(right.0, right.1, thing_size, 0.0),
                    ),
                ],
                &bystanders,
                rest,
                tempo,
            );
            if hidden && choice.cover_lift == CoverLift::Sideways {
                // Towards where the bowl goes, so the leg clears the back row as the
                // straight lift does.
                let (aside, up) = SIDEWAYS_LIFT;
                let toward = (left.0 - right.0).signum();
                c.pick(0, up);
                let hand = c.current[c.hand()].position;
                c.hand_to(0.5, [hand[0] + toward * aside, hand[1], hand[2]], None);
                c.hand_to(
                    0.4,
                    [
                        hand[0] + toward * aside,
                        hand[1],
                        hand[2] + BOWL_LIFT_HEIGHT - up,
                    ],
                    None,
                );
            } else {
                c.pick(0, BOWL_LIFT_HEIGHT);
            }
            if hidden {
                c.place_at(left.0, left.1, 0.0);
            } else if choice.cover_drop == CoverDrop::Sideways {
                // The mirror of the sideways lift: from the side the bowl comes from.
                let (aside, up) = SIDEWAYS_LIFT;
                let beside = right.0 + (left.0 - right.0).signum() * aside;
                let (_, offset) = c.held?;
                let hand_over = |x: f64, bottom_z: f64| {
                    [
                        x + offset.x,
                        right.1 + offset.y,
                        bottom_z + bowl_size[2] / 2.0 + offset.z,
                    ]
                };
                let carried_z = c.current[c.hand()].position[2];
                c.hand_to(
                    1.0,
                    [beside + offset.x, right.1 + offset.y, carried_z],
                    None,
                );
                c.hand_to(0.6, hand_over(beside, up), None);
                c.hand_to(0.8, hand_over(right.0, up), None);
                c.hand_to(0.4, hand_over(right.0, 0.0), None);
                c.release();
            } else {
                c.place_at(right.0, right.1, 0.0);
            }
            c
        }
        "pushing" => {
            // The hand rests on the box (or a drawn object) and slides it along the table.
            let pushed = pushed_object(choice.pushed_object, seed);
            let at = match choice.pushed_object {
                // The first scene's place, unchanged (its demonstrations stay the same).
                PushedObject::SmallBox => left,
                // The push ends 2 cm further back than it starts.
                PushedObject::Drawn | PushedObject::Varied => (
                    left.0,
                    clear_of_back_row(&bystanders, left.1 + 0.02, pushed) - 0.02,
                ),
            };
            let mut c = Choreographer::new(
                vec![(
                    entity(pushed),
                    on_table(at.0, at.1, model_size(pushed), 0.0),
                )],
                &bystanders,
                rest,
                tempo,
            );
            let on = c.on_top_of(0);
            c.hand_to(1.0, [on[0], on[1], on[2] + CLEARANCE], None);
            c.hand_to(0.5, on, None);
            c.grasp(0);
            c.hand_to(1.2, [on[0] + 0.16, on[1] + 0.02, on[2]], None);
            c.release();
            c
        }
        "put on top" | "take down" => {
            // As in many MANIAC demonstrations: a cup put on top of a box, or taken down.
            let stacked = action == "take down";
            let (moved_class, base_class) = stacked_pair(choice.stacked_pair, seed);
            let (moved_size, base_size) = (model_size(moved_class), model_size(base_class));
            let (left, right) = match choice.stacked_pair {
                // The first scene's places, unchanged (its demonstrations stay the same).
                StackedPair::CupOnBigBox => (left, right),
                StackedPair::Drawn | StackedPair::Varied => {
                    // Larger objects than the cup and box: the two places move apart, and
                    // forward of the back row, as far as their footprints need.
                    let apart = footprint_radius(moved_class) + footprint_radius(base_class);
                    (
                        (
                            left.0.min(right.0 - apart - ACTING_OBJECT_GAP),
                            clear_of_back_row(&bystanders, left.1, moved_class),
                        ),
                        (right.0, clear_of_back_row(&bystanders, right.1, base_class)),
                    )
                }
            };
            let base_at = on_table(right.0, right.1, base_size, yaw);
            let top = if stacked {
                Placement {
                    position: [
                        right.0,
                        right.1,
                        base_size[2] + CONTACT_GAP + moved_size[2] / 2.0,
                    ],
                    yaw: 0.0,
                }
            } else {
                on_table(left.0, left.1, moved_size, 0.0)
            };
            let mut c = Choreographer::new(
                vec![(entity(moved_class), top), (entity(base_class), base_at)],
                &bystanders,
                rest,
                tempo,
            );
            c.pick(0, 0.10);
            if stacked {
                c.place_at(left.0, left.1, 0.0);
            } else {
                let on = c.top(1) + CONTACT_GAP;
                c.place_at(right.0, right.1, on);
            }
            c
        }
        "stirring" => {
            // A standing spoon, held at its top, stirs the liquid in a bowl (as in MANIAC).
            let (bowl, liquid, spoon) = (
                model_size("bowl"),
                model_size("liquid"),
                model_size("spoon"),
            );
            let mut c = Choreographer::new(
                vec![
                    (entity("spoon"), on_table(left.0, left.1, spoon, yaw)),
                    (entity("bowl"), on_table(right.0, right.1, bowl, 0.0)),
                    (entity("liquid"), on_table(right.0, right.1, liquid, 0.0)),
                ],
                &bystanders,
                rest,
                tempo,
            );
            // A tall spoon: lifted just clear of the bowl, so the hand stays in view.
            c.pick(0, 0.06);
            let (_, offset) = c.held?;
            let spoon_centre_z = liquid[2] - 0.01 + spoon[2] / 2.0;
            let at = |dx: f64, dy: f64, z: f64| {
                [
                    right.0 + dx + offset.x,
                    right.1 + dy + offset.y,
                    z + offset.z,
                ]
            };
            c.hand_to(
                1.0,
                at(0.0, 0.0, bowl[2] + 0.04 + spoon[2] / 2.0),
                Some(0.0),
            );
            c.hand_to(0.6, at(0.0, 0.0, spoon_centre_z), None);
            for round in 0..2 {
                let r = 0.012;
                for k in 1..=4 {
                    let angle = std::f64::consts::FRAC_PI_2 * k as f64 + round as f64 * 0.0;
                    c.hand_to(
                        0.25,
                        at(r * angle.cos(), r * angle.sin(), spoon_centre_z),
                        None,
                    );
                }
            }
            c.hand_to(0.6, at(0.0, 0.0, bowl[2] + 0.04 + spoon[2] / 2.0), None);
            c.place_at(left.0, left.1 - 0.04, 0.0);
            c
        }
        _ => return None,
    };
    choreo.retreat(rest);
    Some(choreo.finish(action, seed, fps, camera))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catalogue objects a script of `action` moves or acts with.
    fn acting_objects(action: &str) -> &'static [&'static str] {
        match action {
            "chopping" => &["cleaver", "cucumber"],
            "cutting" => &["knife", "cucumber"],
            "hiding" => &["bowl", "ball"],
            "uncover" => &["bowl", "apple"],
            "pushing" => &["small_box"],
            "put on top" | "take down" => &["cup", "big_box"],
            "stirring" => &["spoon", "bowl", "liquid"],
            _ => &[],
        }
    }

    /// The touching pairs of frame `index` by exact geometry, at the builder's 2 cm margin.
    fn touching_at(demo: &Demonstration, index: usize) -> Vec<[String; 2]> {
        let unrendered = crate::render::RenderedFrame {
            width: 320,
            height: 240,
            color: Vec::new(),
            depth_mm: Vec::new(),
            visible_pixels: vec![1; demo.entities.len()],
        };
        crate::truth::frame_truth(demo, index, &unrendered, 0.02).touching
    }

    #[test]
    fn every_action_has_a_deterministic_script() {
        for action in ACTIONS {
            let camera = Camera::default_for(320, 240);
            let a = demonstration(action, 3, camera.clone(), 30.0).expect("known action");
            let b = demonstration(action, 3, camera.clone(), 30.0).expect("known action");
            assert!(a.frame_count() > 60, "{action}: {} frames", a.frame_count());
            let last = a.frame_count() - 1;
            assert_eq!(a.state(last), b.state(last), "{action}");
            let other = demonstration(action, 4, camera, 30.0).expect("known action");
            assert_ne!(
                a.state(0),
                other.state(0),
                "{action}: the seed changes the scene"
            );
        }
        assert!(demonstration("juggling", 1, Camera::default_for(32, 24), 30.0).is_none());
    }

    #[test]
    fn drawn_bystanders_vary_with_the_seed_and_come_from_the_actions_pool() {
        let camera = Camera::default_for(320, 240);
        for action in ACTIONS {
            let pool = bystander_pool(action);
            assert!(
                pool.iter().all(|n| !acting_objects(action).contains(n)),
                "{action}"
            );
            let mut scenes = std::collections::BTreeSet::new();
            for seed in 0..40 {
                let draw = |seed| {
                    let choice = SceneChoice {
                        bystanders: Bystanders::Drawn,
                        ..SceneChoice::default()
                    };
                    demonstration_among(action, seed, camera.clone(), 30.0, choice)
                        .expect("known action")
                };
                let demo = draw(seed);
                assert_eq!(
                    demo.entities,
                    draw(seed).entities,
                    "{action}: same seed, same scene"
                );
                let acting = acting_objects(action).len();
                let drawn: Vec<String> = demo.entities[acting..demo.hand_index()]
                    .iter()
                    .map(|e| e.class_name.clone())
                    .collect();
                assert!(drawn.len() <= MAX_DRAWN_BYSTANDERS, "{action}: {drawn:?}");
                assert!(
                    drawn.iter().all(|n| pool.contains(&n.as_str())),
                    "{action}: {drawn:?}"
                );
                scenes.insert(drawn);
            }
            // Every subset of a pool of 2 (4 subsets, in either order) to 6 objects can come up.
            assert!(
                scenes.len() >= 4,
                "{action}: only {} scenes in 40 seeds",
                scenes.len()
            );
        }
        // The MANIAC-like default is unchanged: the fixed set.
        let demo = demonstration("take down", 3, camera, 30.0).expect("known action");
        let names: Vec<&str> = demo
            .entities
            .iter()
            .map(|e| e.class_name.as_str())
            .collect();
        assert_eq!(names, ["cup", "big_box", "bowl", "apple", "hand"]);
    }

    /// The (moved, base) class pairs of 60 seeds of `action` (put on top or take down) as
    /// `choice` stacks them, after checking each stacks them only where the action says: on
    /// each other at the first frame (take down) or the last (put on top), nothing touching
    /// at the other end, and nothing but the hand and the pair touching between.
    fn stacked_pairs_touching_only_where_the_action_says(
        action: &str,
        choice: SceneChoice,
    ) -> std::collections::BTreeSet<(String, String)> {
        let camera = Camera::default_for(320, 240);
        let mut pairs = std::collections::BTreeSet::new();
        for seed in 0..60 {
            let demo = demonstration_among(action, seed, camera.clone(), 30.0, choice)
                .expect("known action");
            let (moved, base) = (&demo.entities[0], &demo.entities[1]);
            pairs.insert((moved.class_name.clone(), base.class_name.clone()));
            let mut stacked = [moved.instance_id.clone(), base.instance_id.clone()];
            stacked.sort();
            let on = vec![stacked];
            let (first, last) = (
                touching_at(&demo, 0),
                touching_at(&demo, demo.frame_count() - 1),
            );
            // Nothing else touches at either end (the hand is out of view then).
            let (before, after) = if action == "take down" {
                (on, Vec::new())
            } else {
                (Vec::new(), on)
            };
            let pair = (&moved.class_name, &base.class_name);
            assert_eq!(first, before, "{action} {seed} {pair:?}: first frame");
            assert_eq!(last, after, "{action} {seed} {pair:?}: last frame");
            // Between them only the hand and the pair touch (no bystander is brushed).
            let acting = [&moved.instance_id, &base.instance_id, &"hand_0".to_owned()];
            for index in 0..demo.frame_count() {
                for touching in touching_at(&demo, index) {
                    assert!(
                        touching.iter().all(|id| acting.contains(&id)),
                        "{action} {seed} {pair:?}: frame {index}: {touching:?}"
                    );
                }
            }
        }
        pairs
    }

    #[test]
    fn drawn_stacked_pairs_come_from_maniac_and_touch_only_where_the_action_says() {
        let camera = Camera::default_for(320, 240);
        let choice = SceneChoice {
            bystanders: Bystanders::Drawn,
            stacked_pair: StackedPair::Drawn,
            ..SceneChoice::default()
        };
        for action in ["put on top", "take down"] {
            let pairs = stacked_pairs_touching_only_where_the_action_says(action, choice);
            for (moved, base) in &pairs {
                let pair = (moved.as_str(), base.as_str());
                assert!(STACKED_PAIRS.contains(&pair), "{action}: {pair:?}");
            }
            assert!(pairs.len() >= 7, "{action}: only {pairs:?} in 60 seeds");
        }
        // The default scene is the first one: a cup and the big box, where they always were.
        let drawn_bystanders = SceneChoice {
            bystanders: Bystanders::Drawn,
            ..SceneChoice::default()
        };
        let demo =
            demonstration_among("put on top", 5, camera, 30.0, drawn_bystanders).expect("known");
        let names: Vec<&str> = demo.entities[..2]
            .iter()
            .map(|e| e.class_name.as_str())
            .collect();
        assert_eq!(names, ["cup", "big_box"]);
    }

    #[test]
    fn varied_stacked_pairs_move_objects_maniac_never_stacks_and_touch_only_where_the_action_says()
    {
        let choice = SceneChoice {
            bystanders: Bystanders::Drawn,
            stacked_pair: StackedPair::Varied,
            ..SceneChoice::default()
        };
        for action in ["put on top", "take down"] {
            let pairs = stacked_pairs_touching_only_where_the_action_says(action, choice);
            let moved: std::collections::BTreeSet<&str> =
                pairs.iter().map(|(m, _)| m.as_str()).collect();
            for (m, base) in &pairs {
                assert!(VARIED_MOVED_OBJECTS.contains(&m.as_str()), "{action}: {m}");
                assert!(VARIED_BASES.contains(&base.as_str()), "{action}: {base}");
            }
            // Most of the list turns up, among them objects no MANIAC stacked pair moves.
            assert!(moved.len() >= 10, "{action}: only {moved:?}");
            for never_stacked in ["spoon", "ball", "carrot", "knife"] {
                assert!(STACKED_PAIRS.iter().all(|(m, _)| *m != never_stacked));
                assert!(
                    moved.contains(never_stacked),
                    "{action}: {never_stacked} not in {moved:?}"
                );
            }
        }
    }

    /// The frames of a hiding or uncover demonstration (as `choice` scripts it, among drawn
    /// bystanders) where the object under the bowl shows at least 100 pixels of a 640 x 480
    /// frame (the occluded detections' threshold) while it touches the bowl.
    fn in_view_touching_bowl(action: &str, choice: SceneChoice, seed: u64) -> Vec<usize> {
        let camera = Camera::default_for(640, 480);
        let choice = SceneChoice {
            bystanders: Bystanders::Drawn,
            ..choice
        };
        let demo = demonstration_among(action, seed, camera, 30.0, choice).expect("known");
        let (bowl, under) = (&demo.entities[0], &demo.entities[1]);
        let expected = if action == "uncover" { "apple" } else { "ball" };
        assert_eq!(
            (bowl.class_name.as_str(), under.class_name.as_str()),
            ("bowl", expected)
        );
        let mut pair = [bowl.instance_id.clone(), under.instance_id.clone()];
        pair.sort();
        (0..demo.frame_count())
            .filter(|&index| touching_at(&demo, index).contains(&pair))
            .filter(|&index| {
                let frame =
                    crate::render::render_frame(&demo.camera, &demo.entities, &demo.state(index));
                frame.visible_pixels[1] >= 100
            })
            .collect()
    }

    /// Every action but `changed` has the same script under `choice` as by default.
    fn assert_only_scripted_differently(changed: &str, choice: SceneChoice) {
        let camera = Camera::default_for(320, 240);
        for action in ACTIONS.iter().filter(|a| **a != changed) {
            let a = demonstration_among(action, 3, camera.clone(), 30.0, choice).expect("known");
            let b = demonstration(action, 3, camera.clone(), 30.0).expect("known");
            assert_eq!(a.frame_count(), b.frame_count(), "{action}");
            let last = a.frame_count() - 1;
            assert_eq!(
                a.state(last / 2).placements,
                b.state(last / 2).placements,
                "{action}"
            );
        }
    }

    fn apple_in_view_touching_bowl(cover_lift: CoverLift, seed: u64) -> Vec<usize> {
        let choice = SceneChoice {
            cover_lift,
            ..SceneChoice::default()
        };
        in_view_touching_bowl("uncover", choice, seed)
    }

    fn ball_in_view_touching_bowl(cover_drop: CoverDrop, seed: u64) -> Vec<usize> {
        let choice = SceneChoice {
            cover_drop,
            ..SceneChoice::default()
        };
        in_view_touching_bowl("hiding", choice, seed)
    }

    #[test]
    fn a_sideways_cover_lift_shows_the_apple_while_it_touches_the_bowl() {
        for seed in [0, 7, 1_000_000] {
            // Straight up, only the last frames before the 2 cm margin runs out (and no saved
            // synthetic uncover shows the apple appear beside the held bowl:
            // `scripts/maniac_separation_ages.py --near-held --synthetic FILE`).
            let straight = apple_in_view_touching_bowl(CoverLift::Straight, seed);
            assert!(straight.len() <= 3, "seed {seed}: straight {straight:?}");
            // Up and aside, the apple shows past the rim through the whole sideways leg.
            let sideways = apple_in_view_touching_bowl(CoverLift::Sideways, seed);
            assert!(sideways.len() >= 8, "seed {seed}: sideways {sideways:?}");
        }
        // Hiding and every other action keep their scripts.
        assert_only_scripted_differently(
            "uncover",
            SceneChoice {
                cover_lift: CoverLift::Sideways,
                ..SceneChoice::default()
            },
        );
    }

    #[test]
    fn a_sideways_cover_drop_shows_the_ball_while_it_touches_the_bowl() {
        for seed in [0, 7, 1_000_000] {
            // Straight down, the ball shows in a frame or two at most while the two touch
            // (and no saved synthetic hiding shows it vanish beside the held bowl:
            // `scripts/maniac_separation_ages.py --near-held --synthetic FILE`).
            let straight = ball_in_view_touching_bowl(CoverDrop::Straight, seed);
            assert!(straight.len() <= 3, "seed {seed}: straight {straight:?}");
            // Down beside it and slid over, the ball shows past the rim as the bowl comes
            // (7-16 frames at these seeds).
            let sideways = ball_in_view_touching_bowl(CoverDrop::Sideways, seed);
            assert!(sideways.len() >= 6, "seed {seed}: sideways {sideways:?}");
            // And ends covered: the last frame shows none of it.
            let demo = demonstration_among(
                "hiding",
                seed,
                Camera::default_for(640, 480),
                30.0,
                SceneChoice {
                    cover_drop: CoverDrop::Sideways,
                    ..SceneChoice::default()
                },
            )
            .expect("known");
            let last = demo.state(demo.frame_count() - 1);
            let frame = crate::render::render_frame(&demo.camera, &demo.entities, &last);
            assert_eq!(frame.visible_pixels[1], 0, "seed {seed}");
        }
        // Every other action keeps its script.
        assert_only_scripted_differently(
            "hiding",
            SceneChoice {
                cover_drop: CoverDrop::Sideways,
                ..SceneChoice::default()
            },
        );
    }

    /// The objects 60 seeds of pushing push as `choice` says, after checking that only the
    /// hand touches each, and that it slides along the table.
    fn pushed_objects_only_the_hand_touches(
        choice: SceneChoice,
    ) -> std::collections::BTreeSet<String> {
        let camera = Camera::default_for(320, 240);
        let mut drawn = std::collections::BTreeSet::new();
        for seed in 0..60 {
            let demo = demonstration_among("pushing", seed, camera.clone(), 30.0, choice)
                .expect("known action");
            let pushed = &demo.entities[0];
            drawn.insert(pushed.class_name.clone());
            let mut expected = [pushed.instance_id.clone(), "hand_0".to_owned()];
            expected.sort();
            let mut pushed_by_hand = false;
            for index in 0..demo.frame_count() {
                for touching in touching_at(&demo, index) {
                    assert_eq!(
                        touching, expected,
                        "{seed} {}: frame {index}",
                        pushed.class_name
                    );
                    pushed_by_hand = true;
                }
            }
            assert!(pushed_by_hand, "{seed}: the hand never touches it");
            let last = demo.frame_count() - 1;
            let (start, end) = (demo.state(0).placements[0], demo.state(last).placements[0]);
            assert!(
                end.position[0] - start.position[0] > 0.15,
                "{seed}: pushed along"
            );
        }
        drawn
    }

    #[test]
    fn drawn_pushed_objects_come_from_maniac_and_only_the_hand_touches_them() {
        let drawn = pushed_objects_only_the_hand_touches(SceneChoice {
            bystanders: Bystanders::Drawn,
            pushed_object: PushedObject::Drawn,
            ..SceneChoice::default()
        });
        assert!(
            drawn.iter().all(|d| PUSHED_OBJECTS.contains(&d.as_str())),
            "{drawn:?}"
        );
        assert!(drawn.len() >= 4, "only {drawn:?} in 60 seeds");
    }

    #[test]
    fn varied_pushed_objects_include_objects_maniac_never_pushes() {
        let drawn = pushed_objects_only_the_hand_touches(SceneChoice {
            bystanders: Bystanders::Drawn,
            pushed_object: PushedObject::Varied,
            ..SceneChoice::default()
        });
        assert!(
            drawn
                .iter()
                .all(|d| VARIED_PUSHED_OBJECTS.contains(&d.as_str())),
            "{drawn:?}"
        );
        assert!(drawn.len() >= 9, "only {drawn:?} in 60 seeds");
        for never_pushed in ["apple", "plate", "carrot"] {
            assert!(!PUSHED_OBJECTS.contains(&never_pushed));
            assert!(
                drawn.contains(never_pushed),
                "{never_pushed} not in {drawn:?}"
            );
        }
    }

    #[test]
    fn a_grasped_object_follows_the_hand() {
        let demo =
            demonstration("put on top", 1, Camera::default_for(320, 240), 30.0).expect("known");
        let start = demo.state(0).placements[0].position;
        let end = demo.state(demo.frame_count() - 1).placements[0].position;
        let base = demo.state(0).placements[1].position;
        // The cup ends above the big box, the box never moves.
        assert!((end[0] - base[0]).abs() < 1e-9 && (end[1] - base[1]).abs() < 1e-9);
        assert!(end[2] > start[2]);
        assert_eq!(
            demo.state(demo.frame_count() - 1).placements[1].position,
            base
        );
    }
}
