//! Scenes for unit tests.

use crate::graph::{RelationSet, SceneGraph, SceneObject};
use crate::schema::Schema;

/// A one-step MANIAC scene: `objects` as (instance, class name), then symmetric relations
/// as (object index, object index, relation name).
pub(crate) fn maniac_scene(
    schema: &Schema,
    objects: &[(&str, &str)],
    relations: &[(usize, usize, &str)],
) -> SceneGraph {
    let mut g = SceneGraph::new("d", 0);
    for (instance, name) in objects {
        let class = schema.class_id(name).expect("class");
        g.objects.push(SceneObject::new(*instance, class));
    }
    for (a, b, relation) in relations {
        let id = schema.relation_id(relation).expect("relation");
        g.add_symmetric_relation(*a, *b, RelationSet::single(id));
    }
    g
}

/// The same scene in two steps (frames 1 and 2), joined into one window.
pub(crate) fn two_step_window(
    schema: &Schema,
    objects: &[(&str, &str)],
    relations: &[(usize, usize, &str)],
) -> SceneGraph {
    let step = |frame| {
        let mut g = maniac_scene(schema, objects, relations);
        g.frames = vec![frame];
        g
    };
    let (a, b) = (step(1), step(2));
    crate::window::concat_window(&[&a, &b], schema.temporal_relation)
}
