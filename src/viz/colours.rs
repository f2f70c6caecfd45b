//! Colours of the recording: one per ground-truth class (logged once as an
//! `AnnotationContext` keyed by the simulator's class ids, so every entity that carries
//! class ids is coloured consistently), and fixed colours for the detector's and the
//! scorer's layers.

use rerun::datatypes::{ClassDescriptionMapElem, Rgba32};
use sim::truth::CLASS_MAP;

/// Colour of each class id of [`sim::truth::CLASS_MAP`], in id order (none, building,
/// pole, tree, bin, bus shelter, car, bike, pedestrian).
pub const CLASS_COLOURS: [[u8; 3]; 9] = [
    [128, 128, 128],
    [150, 150, 165],
    [255, 200, 0],
    [40, 170, 60],
    [170, 110, 40],
    [130, 90, 210],
    [40, 130, 255],
    [0, 210, 210],
    [255, 80, 170],
];

/// A person's name for each colour of [`CLASS_COLOURS`], same order.
pub const CLASS_COLOUR_NAMES: [&str; 9] = [
    "grey",
    "blue-grey",
    "yellow",
    "green",
    "brown",
    "purple",
    "blue",
    "cyan",
    "pink",
];

/// The legend of the recording (a Markdown text document): the class colours of the
/// static geometry and the returns, which carry no labels, and the colours of the
/// detector's and the scorer's layers.
pub fn legend_markdown() -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "**Legend.** Static geometry (buildings, furniture, parked cars) and the returns \
         are coloured by their ground-truth class and carry no labels; hover over one to \
         see its class. Labels are on moving objects within range and on detections.\n\n\
         | class | colour |\n|---|---|\n",
    );
    for ((_, name), colour) in CLASS_MAP.iter().zip(CLASS_COLOUR_NAMES).skip(1) {
        let _ = writeln!(s, "| {name} | {colour} |");
    }
    s.push_str(
        "\n| layer | colour |\n|---|---|\n\
         | returns by outcome (sensor view): TP / FP / FN / TN | green / red / orange / white |\n\
         | cluster 3σ ellipse: dynamic / static / not classified | red / grey / yellow |\n\
         | previous clusters (ICP-aligned) | light blue |\n\
         | association (previous → current mean) | white line |\n\
         | dynamic detection (3σ box, labelled with its score) | red box |\n\
         | occlusion demotion | magenta dot |\n\
         | confirmed track: moving / static (arrow = 1 s, 2σ ellipse) | orange / sky blue |\n\
         | ground-truth outline (labelled when moving within range) | class colour |\n\
         | ego, trail, field of view | white |\n\
         | routes | dark grey |\n\n\
         Time series: TPR and FPR so far (probabilistic), registration translation error (m), \
         ICP iterations; red crosses mark scans whose registration failed.\n",
    );
    s
}

/// Outcome colour of a return in a cluster scored true negative.
pub const TRUE_NEGATIVE: [u8; 4] = [235, 235, 235, 255];
/// Outcome colour of a return in a cluster not counted (ignored by the scorer).
pub const IGNORED: [u8; 4] = [120, 120, 120, 255];
/// Marker colour of the scans whose registration failed.
pub const REGISTRATION_FAILED: [u8; 4] = [255, 40, 40, 255];

/// The annotation context: every class id with its name and colour.
pub fn annotation_context() -> rerun::AnnotationContext {
    let classes: Vec<ClassDescriptionMapElem> = CLASS_MAP
        .iter()
        .zip(CLASS_COLOURS)
        .map(|((id, name), [r, g, b])| (u16::from(*id), *name, Rgba32::from_rgb(r, g, b)).into())
        .collect();
    rerun::AnnotationContext::new(classes)
}

/// A cluster the probabilistic scheme calls dynamic.
pub const DYNAMIC: [u8; 4] = [255, 50, 50, 255];
/// A cluster the probabilistic scheme calls static.
pub const STATIC: [u8; 4] = [170, 170, 170, 255];
/// A cluster without a correspondence (not classified).
pub const UNKNOWN: [u8; 4] = [230, 210, 60, 255];
/// The earlier (ICP-aligned) clusters.
pub const PREVIOUS: [u8; 4] = [90, 140, 255, 200];
/// Association lines.
pub const ASSOCIATION: [u8; 4] = [255, 255, 255, 160];
/// Clusters demoted to static by occlusion checking.
pub const OCCLUDED: [u8; 4] = [220, 80, 255, 255];
/// A confirmed track whose cluster is labelled dynamic.
pub const TRACK_MOVING: [u8; 4] = [255, 120, 40, 255];
/// A confirmed track whose cluster is labelled static.
pub const TRACK_STATIC: [u8; 4] = [120, 200, 255, 255];
/// True positive marker.
pub const TRUE_POSITIVE: [u8; 4] = [40, 220, 70, 255];
/// False positive marker.
pub const FALSE_POSITIVE: [u8; 4] = [255, 40, 40, 255];
/// False negative (missed object) marker.
pub const FALSE_NEGATIVE: [u8; 4] = [255, 150, 0, 255];
/// The ego vehicle and its trail.
pub const EGO: [u8; 4] = [255, 255, 255, 255];
/// The sensor's field of view.
pub const FIELD_OF_VIEW: [u8; 4] = [255, 255, 255, 60];
/// Routes of the agents and the ego.
pub const ROUTE: [u8; 4] = [110, 110, 110, 140];

/// The colour of a cluster label.
pub fn label(label: detector::Label) -> [u8; 4] {
    match label {
        detector::Label::Dynamic => DYNAMIC,
        detector::Label::Static => STATIC,
        detector::Label::Unknown => UNKNOWN,
    }
}
