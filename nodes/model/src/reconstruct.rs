//! Post-processing of the count decoder: the scene graph a window's code decodes to.

use manigraph_core::{RelationId, RelationSet, SceneGraph, SceneObject, Schema};
use tch::{Kind, Tensor};

use crate::batch::Batch;
use crate::error::{ModelError, Result};
use crate::network::Forward;

/// The decoded graph of every window of `batch` (`inputs` are the windows it was made
/// from, in order). Each filled slot becomes an object of its decoded step and class; each
/// ordered pair whose edge-exists logit is positive gets the relation types whose logits are
/// positive (the likeliest one when none is: the decoder says the pair is related). A slot
/// takes the instance name of the input node in it when that node has the decoded step and
/// class, so that both pictures put an object at the same place; otherwise `slot K`.
pub fn decoded_graphs(
    out: &Forward,
    batch: &Batch,
    inputs: &[&SceneGraph],
    schema: &Schema,
) -> Result<Vec<SceneGraph>> {
    let missing = || {
        ModelError::Invalid(
            "the model has no count decoder (reconstruction: count-slots): it does not \
             decode slots into objects"
                .into(),
        )
    };
    let (classes, steps, exists, relations) = match (
        &out.slot_classes,
        &out.slot_steps,
        &out.adjacency_logits,
        &out.relation_logits,
    ) {
        (Some(c), Some(s), Some(a), Some(r)) => (c, s, a, r),
        _ => return Err(missing()),
    };
    // The batch must hold these windows node for node (not, e.g., windows that lost their
    // uninvolved objects), or the slots would name the wrong input objects.
    let sizes: Vec<i64> = inputs.iter().map(|g| g.objects.len() as i64).collect();
    if sizes != batch.graph_sizes {
        return Err(ModelError::Invalid(format!(
            "the batch's windows ({} of {:?} nodes) are not the {} input windows ({:?} nodes)",
            batch.num_graphs,
            batch.graph_sizes,
            inputs.len(),
            sizes
        )));
    }
    let ints = |t: &Tensor| Vec::<i64>::try_from(t.flatten(0, -1).to_kind(Kind::Int64));
    let floats = |t: &Tensor| Vec::<f32>::try_from(t.flatten(0, -1).to_kind(Kind::Float));
    let (classes, steps) = (ints(classes)?, ints(steps)?);
    let (exists, relations) = (floats(exists)?, floats(relations)?);
    let n = batch.max_nodes as usize;
    let r = batch.num_relations as usize;
    let empty = batch.num_classes;
    let mut decoded = Vec::with_capacity(inputs.len());
    let mut first_node = 0usize;
    for (g, input) in inputs.iter().enumerate() {
        // Which input object sits in each slot.
        let mut occupant = vec![None; n];
        for k in 0..input.objects.len() {
            if let Some(slot) = usize::try_from(batch.node_slot[first_node + k])
                .ok()
                .filter(|&s| s < n)
            {
                occupant[slot] = Some(k);
            }
        }
        first_node += input.objects.len();
        let mut graph = SceneGraph {
            sequence: input.sequence.clone(),
            frames: input.frames.clone(),
            objects: Vec::new(),
            relations: Vec::new(),
        };
        // (order key, slot, object): objects matched to an input node keep the input's
        // order, so that both pictures place every object alike; the others follow.
        let mut placed = Vec::new();
        for slot in 0..n {
            let class = classes[g * n + slot];
            if class >= empty {
                continue;
            }
            let class_id = u16::try_from(class)
                .map_err(|_| ModelError::Invalid(format!("decoded class {class}")))?;
            let step = u32::try_from(steps[g * n + slot]).unwrap_or_default();
            let matched = occupant[slot]
                .filter(|&k| input.objects[k].class == class_id && input.objects[k].step == step);
            let (key, instance) = match matched {
                Some(k) => (k, input.objects[k].instance.clone()),
                None => (input.objects.len() + slot, format!("slot {slot}")),
            };
            let mut object = SceneObject::new(instance, class_id);
            object.step = step;
            placed.push((key, slot, object));
        }
        placed.sort_by_key(|(key, _, _)| *key);
        let mut object_of_slot = vec![None; n];
        for (index, (_, slot, object)) in placed.into_iter().enumerate() {
            object_of_slot[slot] = Some(index);
            graph.objects.push(object);
        }
        for a in 0..n {
            for b in (0..n).filter(|&b| b != a) {
                let (Some(source), Some(target)) = (object_of_slot[a], object_of_slot[b]) else {
                    continue;
                };
                let pair = g * n * n + a * n + b;
                if exists[pair] <= 0.0 {
                    continue;
                }
                let logits = &relations[pair * r..(pair + 1) * r];
                let mut types = RelationSet::EMPTY;
                let relation = |k: usize| RelationId::try_from(k).unwrap_or(RelationId::MAX);
                for (k, _) in logits.iter().enumerate().filter(|(_, l)| **l > 0.0) {
                    types = types.with(relation(k));
                }
                if types == RelationSet::EMPTY {
                    let likeliest = logits
                        .iter()
                        .enumerate()
                        .max_by(|x, y| x.1.total_cmp(y.1))
                        .map_or(0, |(k, _)| k);
                    types = RelationSet::single(relation(likeliest));
                }
                graph.add_relation(source, target, types);
            }
        }
        graph
            .validate(Some(schema))
            .map_err(|e| ModelError::Invalid(format!("decoded window {g}: {e}")))?;
        decoded.push(graph);
    }
    Ok(decoded)
}
