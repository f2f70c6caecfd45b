//! Reading an OSM PBF file into plain maps keyed by OSM id (so that every later pass
//! iterates in id order, whatever the file's block order).

use std::collections::BTreeMap;
use std::path::Path;

use osmpbf::{BlobDecode, BlobReader, Element, RelMemberType};

use super::OsmError;

/// Tags of one element.
pub(crate) type Tags = BTreeMap<String, String>;

/// A way: its node references in order and its tags.
#[derive(Clone, Debug, Default)]
pub(crate) struct Way {
    pub refs: Vec<i64>,
    pub tags: Tags,
}

/// What a relation member is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MemberKind {
    Node,
    Way,
    Relation,
}

/// One member of a relation.
#[derive(Clone, Debug)]
pub(crate) struct Member {
    pub kind: MemberKind,
    pub id: i64,
    pub role: String,
}

/// A relation: its members in order and its tags.
#[derive(Clone, Debug, Default)]
pub(crate) struct Relation {
    pub members: Vec<Member>,
    pub tags: Tags,
}

/// Everything the importer uses from a PBF file.
#[derive(Clone, Debug, Default)]
pub(crate) struct OsmData {
    /// The header's bounding box, `[min_lon, min_lat, max_lon, max_lat]`, when it has one.
    pub header_bbox: Option<[f64; 4]>,
    /// Every node's location: `[lat, lon]`, degrees.
    pub nodes: BTreeMap<i64, [f64; 2]>,
    /// The tags of the nodes that have any.
    pub node_tags: BTreeMap<i64, Tags>,
    /// Every way.
    pub ways: BTreeMap<i64, Way>,
    /// Every relation.
    pub relations: BTreeMap<i64, Relation>,
}

impl OsmData {
    /// Bounds of the node locations, `[min_lon, min_lat, max_lon, max_lat]`.
    pub fn node_bounds(&self) -> Option<[f64; 4]> {
        let mut bounds: Option<[f64; 4]> = None;
        for &[lat, lon] in self.nodes.values() {
            let b = bounds.get_or_insert([lon, lat, lon, lat]);
            *b = [b[0].min(lon), b[1].min(lat), b[2].max(lon), b[3].max(lat)];
        }
        bounds
    }
}

fn tags<'a>(iter: impl Iterator<Item = (&'a str, &'a str)>) -> Tags {
    iter.map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

/// Reads the whole file.
pub(crate) fn read(path: &Path) -> Result<OsmData, OsmError> {
    let read_error = |source: osmpbf::Error| OsmError::Read {
        path: path.to_path_buf(),
        source,
    };
    let reader = BlobReader::from_path(path).map_err(read_error)?;
    let mut data = OsmData::default();
    for (index, blob) in reader.enumerate() {
        let blob = blob.map_err(read_error)?;
        // osmpbf panics on some malformed data (an unknown relation member type, say):
        // contained here, so that a bad file is an error, never a crash.
        let decoded = contained(|| -> Result<(), osmpbf::Error> {
            match blob.decode()? {
                BlobDecode::OsmHeader(header) => {
                    if let Some(b) = header.bbox() {
                        data.header_bbox = Some([b.left, b.bottom, b.right, b.top]);
                    }
                }
                BlobDecode::OsmData(block) => {
                    block.for_each_element(|element| add(&mut data, element));
                }
                BlobDecode::Unknown(_) => {}
            }
            Ok(())
        });
        match decoded {
            Ok(result) => result.map_err(read_error)?,
            Err(message) => {
                return Err(OsmError::Malformed {
                    path: path.to_path_buf(),
                    blob: index,
                    message,
                });
            }
        }
    }
    Ok(data)
}

thread_local! {
    /// Set while [`contained`] runs: its panics are reported as errors, not printed.
    static CONTAINING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, turning a panic into `Err(its message)`. The panic is not printed (the
/// panic hook, wrapped once, stays silent on this thread while `f` runs).
fn contained<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static QUIET_HOOK: std::sync::Once = std::sync::Once::new();
    QUIET_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CONTAINING.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    let was = CONTAINING.with(|c| c.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CONTAINING.with(|c| c.set(was));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the OSM reader failed".to_string())
    })
}

fn add(data: &mut OsmData, element: Element<'_>) {
    match element {
        Element::Node(node) => {
            data.nodes.insert(node.id(), [node.lat(), node.lon()]);
            let t = tags(node.tags());
            if !t.is_empty() {
                data.node_tags.insert(node.id(), t);
            }
        }
        Element::DenseNode(node) => {
            data.nodes.insert(node.id(), [node.lat(), node.lon()]);
            let t = tags(node.tags());
            if !t.is_empty() {
                data.node_tags.insert(node.id(), t);
            }
        }
        Element::Way(way) => {
            data.ways.insert(
                way.id(),
                Way {
                    refs: way.refs().collect(),
                    tags: tags(way.tags()),
                },
            );
        }
        Element::Relation(relation) => {
            let members = relation
                .members()
                .map(|m| Member {
                    kind: match m.member_type {
                        RelMemberType::Node => MemberKind::Node,
                        RelMemberType::Way => MemberKind::Way,
                        RelMemberType::Relation => MemberKind::Relation,
                    },
                    id: m.member_id,
                    role: m.role().unwrap_or_default().to_string(),
                })
                .collect();
            data.relations.insert(
                relation.id(),
                Relation {
                    members,
                    tags: tags(relation.tags()),
                },
            );
        }
    }
}
