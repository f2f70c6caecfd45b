//! The default blueprint: the layout a person sees on opening a recording.
//!
//! Sent with every recording (the `.rrd` file of `urbanscan run` / `urbanscan detect` and
//! the live `--rerun` / `--connect` streams), activated at once and made the application's
//! default, so that `rerun run.rrd` opens on it and "Reset blueprint" comes back to it:
//!
//! ```text
//! ┌──────────────────────────────────────┬────────────────────┐
//! │ Sensor (returns by outcome, clusters │ World (following   │
//! │ and ellipses, associations, tracks,  │ the ego)           │
//! │ field of view)                       │                    │
//! ├──────────────────────────┬───────────┼────────────────────┤
//! │ Rates and registration   │ Table I   │ Legend │ Log       │
//! │ ICP iterations           │ so far    │ (tabs, log behind) │
//! └──────────────────────────┴───────────┴────────────────────┘
//! ```
//!
//! The blueprint and selection panels start collapsed; the time panel stays open on the
//! `scan` timeline (the failing scans are marked on it through the registration series).
//!
//! rerun 0.36's Rust blueprint builder (`rerun::blueprint`) cannot set a 2D view's visual
//! bounds, which the views need to open at a useful zoom (the sensor view on the scan's
//! near range, the world view on the ego's surroundings rather than the whole city). So
//! the blueprint is written here with the blueprint archetypes themselves, as that
//! builder does: containers, views, their contents and properties, the viewport and the
//! panels, logged to an in-memory blueprint stream and sent through the recording with
//! [`RecordingStream::send_blueprint`].

use rerun::blueprint::components::{
    ActiveTab, AutoLayout, AutoViews, ColumnShare, ContainerKind, IncludedContent, PanelState,
    QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use rerun::components::Name;
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg, RecordingId};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, TimePanelBlueprint, ViewBlueprint, ViewContents,
    ViewportBlueprint, VisualBounds2D,
};
use rerun::{RecordingStream, RecordingStreamBuilder, RecordingStreamResult};

use super::{APPLICATION_ID, SCAN_TIMELINE, entities};

/// Name of the sensor view.
pub const SENSOR_VIEW: &str = "Sensor";
/// Name of the world view.
pub const WORLD_VIEW: &str = "World (following the ego)";
/// Name of the time series view of the rates, the registration error and failures.
pub const SERIES_VIEW: &str = "Rates and registration";
/// Name of the time series view of the ICP iterations (below the other).
pub const ITERATIONS_VIEW: &str = "ICP iterations";
/// Name of the Table I view.
pub const TABLE_VIEW: &str = "Table I so far";
/// Name of the legend view.
pub const LEGEND_VIEW: &str = "Legend";
/// Name of the log view.
pub const LOG_VIEW: &str = "Log";

/// Half the width and half the height (metres) the sensor view opens on, around
/// `SENSOR_VIEW_CENTRE` (x forward, y left: the field of view ahead of the sensor).
pub const SENSOR_VIEW_HALF: [f64; 2] = [22.0, 16.0];
/// Centre of the sensor view's opening bounds, metres in the sensor frame.
pub const SENSOR_VIEW_CENTRE: [f64; 2] = [14.0, 0.0];
/// Half the width and half the height (metres) of the world view around the ego.
pub const WORLD_VIEW_HALF: [f64; 2] = [45.0, 45.0];

/// A view of the layout.
struct View {
    id: u16,
    class: &'static str,
    name: &'static str,
    origin: String,
    contents: Vec<String>,
    /// `[x_min, x_max, y_min, y_max]` of a 2D view, metres in the origin's frame.
    bounds: Option<[f64; 4]>,
}

/// A node of the layout: a container of nodes, or a view.
enum Node {
    Container {
        id: u16,
        kind: ContainerKind,
        children: Vec<Node>,
        shares: Vec<f32>,
        active: Option<u16>,
    },
    View(View),
}

/// The id of a container or view: a UUID of our own (stable from one recording to the
/// next; only the blueprint store's id is new each time).
fn uuid(id: u16) -> [u8; 16] {
    let mut bytes = *b"urbanscan-view\0\0";
    let [hi, lo] = id.to_be_bytes();
    bytes[14] = hi;
    bytes[15] = lo;
    bytes
}

fn uuid_text(id: u16) -> String {
    let b = uuid(id);
    let hex = |range: std::ops::Range<usize>| -> String {
        b.get(range)
            .unwrap_or_default()
            .iter()
            .map(|x| format!("{x:02x}"))
            .collect()
    };
    format!(
        "{}-{}-{}-{}-{}",
        hex(0..4),
        hex(4..6),
        hex(6..8),
        hex(8..10),
        hex(10..16)
    )
}

impl Node {
    fn path(&self) -> String {
        match self {
            Node::Container { id, .. } => format!("container/{}", uuid_text(*id)),
            Node::View(view) => format!("view/{}", uuid_text(view.id)),
        }
    }

    /// Logs the node and its children to the blueprint stream.
    fn log(&self, stream: &RecordingStream) -> RecordingStreamResult<()> {
        match self {
            Node::Container {
                id,
                kind,
                children,
                shares,
                active,
            } => {
                for child in children {
                    child.log(stream)?;
                }
                let mut container = ContainerBlueprint::new(*kind)
                    .with_contents(children.iter().map(|c| IncludedContent(c.path().into())));
                container = match kind {
                    ContainerKind::Horizontal => {
                        container.with_col_shares(shares.iter().map(|s| ColumnShare((*s).into())))
                    }
                    ContainerKind::Vertical => {
                        container.with_row_shares(shares.iter().map(|s| RowShare((*s).into())))
                    }
                    _ => container,
                };
                if let Some(tab) = active {
                    let path = format!("view/{}", uuid_text(*tab));
                    container = container.with_active_tab(ActiveTab(path.as_str().into()));
                }
                stream.log(format!("container/{}", uuid_text(*id)), &container)
            }
            Node::View(view) => {
                let path = self.path();
                stream.log(
                    format!("{path}/ViewContents"),
                    &ViewContents::new(
                        view.contents
                            .iter()
                            .map(|q| QueryExpression(q.clone().into())),
                    ),
                )?;
                stream.log(
                    path.as_str(),
                    &ViewBlueprint::new(ViewClass(view.class.to_string().into()))
                        .with_display_name(Name(view.name.to_string().into()))
                        .with_space_origin(view.origin.clone()),
                )?;
                if let Some([x0, x1, y0, y1]) = view.bounds {
                    let range = rerun::datatypes::Range2D {
                        x_range: rerun::datatypes::Range1D([x0, x1]),
                        y_range: rerun::datatypes::Range1D([y0, y1]),
                    };
                    stream.log(
                        format!("{path}/VisualBounds2D"),
                        &VisualBounds2D::new(range),
                    )?;
                }
                Ok(())
            }
        }
    }
}

/// The layout (see the module documentation).
fn layout() -> Node {
    let root = |relative: &str| format!("/{relative}");
    let [sx, sy] = SENSOR_VIEW_HALF;
    let [cx, cy] = SENSOR_VIEW_CENTRE;
    let [wx, wy] = WORLD_VIEW_HALF;
    let sensor = View {
        id: 1,
        class: "2D",
        name: SENSOR_VIEW,
        origin: root(entities::SENSOR),
        contents: vec!["$origin/**".to_string()],
        bounds: Some([cx - sx, cx + sx, cy - sy, cy + sy]),
    };
    let world = View {
        id: 2,
        class: "2D",
        name: WORLD_VIEW,
        origin: root(entities::FOLLOW),
        contents: vec![format!("/{}/**", entities::WORLD)],
        bounds: Some([-wx, wx, -wy, wy]),
    };
    // Two plots in one panel: the series of the 0–1 scale (rates, error in metres, the
    // failure markers at 1) would be flattened beside the ICP iterations (tens).
    let series = View {
        id: 3,
        class: "TimeSeries",
        name: SERIES_VIEW,
        origin: "/".to_string(),
        contents: [
            entities::RUNNING_TPR,
            entities::RUNNING_FPR,
            entities::REG_TRANSLATION,
            entities::REG_FAILED,
        ]
        .iter()
        .map(|p| root(p))
        .collect(),
        bounds: None,
    };
    let iterations = View {
        id: 7,
        class: "TimeSeries",
        name: ITERATIONS_VIEW,
        origin: "/".to_string(),
        contents: vec![root(entities::ICP_ITERATIONS)],
        bounds: None,
    };
    let plots = Node::Container {
        id: 104,
        kind: ContainerKind::Vertical,
        children: vec![Node::View(series), Node::View(iterations)],
        shares: vec![1.6, 1.0],
        active: None,
    };
    let text = |id: u16, class: &'static str, name: &'static str, path: &str| View {
        id,
        class,
        name,
        origin: root(path),
        contents: vec!["$origin/**".to_string()],
        bounds: None,
    };
    let table = text(4, "TextDocument", TABLE_VIEW, entities::TABLE);
    let legend = text(5, "TextDocument", LEGEND_VIEW, entities::LEGEND);
    let log = text(6, "TextLog", LOG_VIEW, entities::LOG);
    let top = Node::Container {
        id: 101,
        kind: ContainerKind::Horizontal,
        children: vec![Node::View(sensor), Node::View(world)],
        shares: vec![2.0, 1.0],
        active: None,
    };
    let notes = Node::Container {
        id: 102,
        kind: ContainerKind::Tabs,
        children: vec![Node::View(legend), Node::View(log)],
        shares: Vec::new(),
        active: Some(5),
    };
    let bottom = Node::Container {
        id: 103,
        kind: ContainerKind::Horizontal,
        children: vec![plots, Node::View(table), notes],
        shares: vec![2.0, 1.3, 1.0],
        active: None,
    };
    Node::Container {
        id: 100,
        kind: ContainerKind::Vertical,
        children: vec![top, bottom],
        shares: vec![2.4, 1.0],
        active: None,
    }
}

/// The messages of the default blueprint (a blueprint store of its own, new id).
fn messages() -> RecordingStreamResult<Vec<LogMsg>> {
    let (stream, storage) = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(RecordingId::random())
        .blueprint()
        .memory()?;
    // The viewer reads blueprints on this timeline.
    stream.set_time_sequence("blueprint", 0);
    let root = layout();
    root.log(&stream)?;
    let root_id = match &root {
        Node::Container { id, .. } => *id,
        Node::View(view) => view.id,
    };
    stream.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(rerun::datatypes::Uuid {
                bytes: uuid(root_id),
            }))
            .with_auto_layout(AutoLayout(false.into()))
            .with_auto_views(AutoViews(false.into())),
    )?;
    for panel in ["blueprint_panel", "selection_panel"] {
        stream.log(
            panel,
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
    }
    stream.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Expanded)
            .with_timeline(TimelineName(SCAN_TIMELINE.to_string().into())),
    )?;
    Ok(storage.take())
}

/// Sends the default blueprint through `rec` (to every sink: into the file, to the live
/// viewer), activated at once and made the application's default.
pub fn send_default(rec: &RecordingStream) -> RecordingStreamResult<()> {
    let msgs = messages()?;
    let Some(blueprint_id) = msgs.iter().find_map(|m| match m {
        LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
        _ => None,
    }) else {
        return Ok(());
    };
    rec.send_blueprint(
        msgs,
        BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}

/// The names of the views of the default blueprint, in layout order.
pub const VIEW_NAMES: [&str; 7] = [
    SENSOR_VIEW,
    WORLD_VIEW,
    SERIES_VIEW,
    ITERATIONS_VIEW,
    TABLE_VIEW,
    LEGEND_VIEW,
    LOG_VIEW,
];
