//! RViz markers of a scene graph: a cube per object (its box), a sphere for the hand, a
//! line between every touching pair, a text label per node.

use manigraph_msgs::{ColorRGBA, Marker, MarkerArray, Point, SceneGraph, Vector3};

fn color(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

pub fn scene_graph_markers(graph: &SceneGraph) -> MarkerArray {
    let base = |id: i32, kind: i32| Marker {
        header: graph.header.clone(),
        ns: "scene_graph".into(),
        id,
        r#type: kind,
        action: Marker::ADD,
        ..Marker::default()
    };
    let mut markers = vec![Marker {
        action: Marker::DELETEALL,
        ..base(0, Marker::CUBE)
    }];
    for (i, o) in graph.objects.iter().enumerate() {
        let id = 1 + 2 * i as i32;
        let is_box = o.box_size.x > 0.0 && o.box_size.y > 0.0 && o.box_size.z > 0.0;
        markers.push(Marker {
            pose: o.pose.clone(),
            scale: if is_box {
                o.box_size.clone()
            } else {
                Vector3 {
                    x: 0.05,
                    y: 0.05,
                    z: 0.05,
                }
            },
            color: if is_box {
                color(0.2, 0.6, 1.0, 0.5)
            } else {
                color(1.0, 0.6, 0.2, 0.8)
            },
            ..base(id, if is_box { Marker::CUBE } else { Marker::SPHERE })
        });
        let mut label_pose = o.pose.clone();
        label_pose.position.y -= o.box_size.y / 2.0 + 0.03;
        markers.push(Marker {
            pose: label_pose,
            scale: Vector3 {
                z: 0.03,
                ..Vector3::default()
            },
            color: color(1.0, 1.0, 1.0, 1.0),
            text: format!("{} ({})", o.class_name, o.instance_id),
            ..base(id + 1, Marker::TEXT_VIEW_FACING)
        });
    }
    let mut lines = Marker {
        scale: Vector3 {
            x: 0.005,
            ..Vector3::default()
        },
        color: color(1.0, 0.2, 0.2, 1.0),
        pose: manigraph_msgs::Pose {
            orientation: manigraph_msgs::Quaternion {
                w: 1.0,
                ..Default::default()
            },
            ..Default::default()
        },
        ..base(1 + 2 * graph.objects.len() as i32, Marker::LINE_LIST)
    };
    for r in &graph.relations {
        // One line per unordered touching pair.
        if r.relation_type == "touching" && r.subject < r.object {
            for k in [r.subject, r.object] {
                if let Some(o) = graph.objects.get(k as usize) {
                    let p = &o.pose.position;
                    lines.points.push(Point {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    });
                }
            }
        }
    }
    markers.push(lines);
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::{Relation, SceneObject};

    #[test]
    fn one_cube_and_label_per_object_and_a_line_per_touching_pair() {
        let object = |id: &str, x: f64| SceneObject {
            class_name: "Cup".into(),
            instance_id: id.into(),
            pose: manigraph_msgs::Pose {
                position: Point { x, y: 0.0, z: 1.0 },
                ..Default::default()
            },
            box_size: Vector3 {
                x: 0.1,
                y: 0.1,
                z: 0.1,
            },
            confidence: 1.0,
        };
        let relation = |s, o, t: &str| Relation {
            subject: s,
            object: o,
            relation_type: t.into(),
        };
        let graph = SceneGraph {
            objects: vec![object("a", 0.0), object("b", 0.1), object("c", 0.5)],
            relations: vec![
                relation(0, 1, "touching"),
                relation(1, 0, "touching"),
                relation(0, 2, "noconnection"),
            ],
            ..SceneGraph::default()
        };
        let m = scene_graph_markers(&graph);
        assert_eq!(m.markers[0].action, Marker::DELETEALL);
        assert_eq!(
            m.markers
                .iter()
                .filter(|m| m.r#type == Marker::CUBE)
                .count(),
            4
        );
        let lines = m.markers.last().expect("lines");
        assert_eq!(lines.r#type, Marker::LINE_LIST);
        assert_eq!(lines.points.len(), 2);
        assert!(m.markers.iter().any(|m| m.text == "Cup (c)"));
    }
}
