//! glTF import, the node tree: parents, local and world matrices, which nodes are skeleton
//! joints, and the raw skeleton built from them (in node order, before it is sorted).

use std::collections::HashMap;

use glam::Mat4;

use crate::{
    io::ImportError,
    math::Transform,
    skeleton::{RawJoint, RawSkeleton},
};

/// Largest node count accepted.
const MAX_NODES: usize = 1 << 20;

/// The file's nodes with their hierarchy and transforms (checked: one parent each, no cycles,
/// finite transforms).
pub(super) struct NodeTree<'a> {
    /// Every node, in file order.
    pub nodes: Vec<gltf::Node<'a>>,
    /// Parent node of each node.
    pub parent: Vec<Option<usize>>,
    /// Each node's local matrix.
    pub local: Vec<Mat4>,
    /// Each node's world matrix (the node pose).
    pub world: Vec<Mat4>,
}

/// Reads the node hierarchy. Too many nodes or none, a node with two parents, a cycle or a
/// non-finite transform is an error (checked in that order).
pub(super) fn read_tree<'a>(doc: &'a gltf::Document) -> Result<NodeTree<'a>, ImportError> {
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    if nodes.len() > MAX_NODES {
        return Err(ImportError::gltf("nodes", format!("{} nodes is more than supported", nodes.len())));
    }
    if nodes.is_empty() {
        return Err(ImportError::gltf("nodes", "the file has no nodes, so there is no skeleton"));
    }
    let parent = node_parents(&nodes)?;
    check_acyclic(&parent)?;
    let local: Vec<Mat4> = nodes.iter().map(|n| Mat4::from_cols_array_2d(&n.transform().matrix())).collect();
    for (i, m) in local.iter().enumerate() {
        if !m.is_finite() {
            return Err(ImportError::gltf(format!("nodes[{i}]"), "transform holds NaN or infinity"));
        }
    }
    let world = world_matrices(&parent, &local);
    Ok(NodeTree { nodes, parent, local, world })
}

/// The parent of every node; a node listed as the child of two nodes is an error.
fn node_parents(nodes: &[gltf::Node]) -> Result<Vec<Option<usize>>, ImportError> {
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for n in nodes {
        for c in n.children() {
            let ci = c.index();
            if let Some(p) = parent[ci] {
                return Err(ImportError::gltf(
                    format!("nodes[{ci}]"),
                    format!("is a child of both nodes[{p}] and nodes[{}]", n.index()),
                ));
            }
            parent[ci] = Some(n.index());
        }
    }
    Ok(parent)
}

/// Refuses a hierarchy in which a node is its own ancestor.
fn check_acyclic(parent: &[Option<usize>]) -> Result<(), ImportError> {
    for start in 0..parent.len() {
        let mut cur = start;
        let mut steps = 0;
        while let Some(p) = parent[cur] {
            steps += 1;
            if p == start || steps > parent.len() {
                return Err(ImportError::gltf(
                    format!("nodes[{start}]"),
                    "the node hierarchy has a cycle (a node is its own ancestor)",
                ));
            }
            cur = p;
        }
    }
    Ok(())
}

/// Name of the node added above joint trees that sit under separate scene roots.
pub(super) const SCENE_ROOT: &str = "scene root";

/// When the joints (as [`choose_joints`] picks them) lie in separate trees with no common parent
/// node, as a VRM 0.x avatar's hair and secondary roots beside its body, or a VRMA's expression
/// and lookAt nodes beside its hips: the scene is their common root, so a node [`SCENE_ROOT`]
/// (identity transform) is added to `json` above those trees' roots, in place of them in every
/// scene that shows them. Node indices do not change (the node is appended). Returns the added
/// node's index and the warning, or `None` when the joints share a root (or the hierarchy is
/// broken, which [`read_tree`] reports).
pub(super) fn add_scene_root(json: &mut serde_json::Value, doc: &gltf::Document) -> Option<(usize, String)> {
    use serde_json::{Value, json};
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let parent = node_parents(&nodes).ok()?;
    check_acyclic(&parent).ok()?;
    let joints = joint_candidates(doc.skins(), &nodes);
    let top = |mut n: usize| {
        while let Some(p) = parent[n] {
            n = p;
        }
        n
    };
    let mut tops: Vec<usize> = joints.iter().map(|&j| top(j)).collect();
    tops.sort_unstable();
    tops.dedup();
    if tops.len() < 2 {
        return None;
    }
    let added = nodes.len();
    json.get_mut("nodes")?.as_array_mut()?.push(json!({"name": SCENE_ROOT, "children": tops}));
    for scene in json.get_mut("scenes").and_then(Value::as_array_mut).into_iter().flatten() {
        let Some(list) = scene.get_mut("nodes").and_then(Value::as_array_mut) else { continue };
        let is_top = |v: &Value| v.as_u64().and_then(|i| usize::try_from(i).ok()).is_some_and(|i| tops.contains(&i));
        if list.iter().any(is_top) {
            list.retain(|v| !is_top(v));
            list.push(json!(added));
        }
    }
    let names: Vec<String> = tops.iter().map(|&t| node_name(&nodes[t])).collect();
    Some((
        added,
        format!(
            "the joints form {} separate trees ({}) under the scene; a node {SCENE_ROOT:?} was added above them as the skeleton root",
            tops.len(),
            names.join(", ")
        ),
    ))
}

/// The nodes a skeleton is made of, before its roots are settled: every skin's joints (in skin
/// order, each once); without skins, every node that holds no mesh and no camera.
fn joint_candidates<'a>(skins: impl IntoIterator<Item = gltf::Skin<'a>>, nodes: &[gltf::Node]) -> Vec<usize> {
    let mut seen = vec![false; nodes.len()];
    let mut out = Vec::new();
    for s in skins {
        for j in s.joints() {
            if let Some(x) = seen.get_mut(j.index())
                && !*x
            {
                *x = true;
                out.push(j.index());
            }
        }
    }
    if out.is_empty() {
        out = nodes.iter().filter(|n| n.mesh().is_none() && n.camera().is_none()).map(gltf::Node::index).collect();
    }
    out
}

/// Which nodes are skeleton joints.
pub(super) struct Joints {
    /// Per node: is it a joint.
    pub is_joint: Vec<bool>,
    /// Joint nodes in the order they were found (skin order, then an added common root).
    pub joint_nodes: Vec<usize>,
    /// Joints with no joint ancestor, before a common root was added.
    pub roots: Vec<usize>,
    /// Name of the common parent node added as the root, when the joints had several roots.
    pub added_root: Option<String>,
}

/// The joint set: the union of all skins' joints; without skins, every node that holds no mesh
/// (and no camera); without those, the first root node (as an added root). Joints with several
/// roots get their common ancestor added as the root; `scene_root` is the node
/// [`add_scene_root`] added, if it did (which has said so already).
pub(super) fn choose_joints(
    skins: &[gltf::Skin],
    tree: &NodeTree,
    scene_root: Option<usize>,
    warnings: &mut Vec<String>,
) -> Result<Joints, ImportError> {
    let mut joint_nodes = joint_candidates(skins.iter().cloned(), &tree.nodes);
    let mut is_joint = vec![false; tree.nodes.len()];
    for &j in &joint_nodes {
        is_joint[j] = true;
    }
    let mut added_root = None;
    if joint_nodes.is_empty() {
        // No skeleton at all (a static or morph-only model, every node a mesh): the first root
        // node stands in as a one-joint skeleton, so the file opens with its meshes (static).
        let root = (0..tree.nodes.len())
            .find(|&n| tree.parent[n].is_none())
            .ok_or_else(|| ImportError::gltf("nodes", "no skin and no root node: the file has no skeleton"))?;
        let name = node_name(&tree.nodes[root]);
        warnings.push(format!(
            "the file has no skeleton (no skin, and every node holds a mesh); node {name:?} stands in as its only joint"
        ));
        is_joint[root] = true;
        joint_nodes.push(root);
        added_root = Some(name);
    }
    // Nearest joint ancestor of each joint; roots have none. Several roots: add their common ancestor.
    let roots: Vec<usize> =
        joint_nodes.iter().copied().filter(|&n| nearest_joint(&tree.parent, &is_joint, n).is_none()).collect();
    let mut joints = Joints { is_joint, joint_nodes, roots, added_root };
    if joints.roots.len() > 1 {
        add_common_root(tree, &mut joints, scene_root, warnings)?;
    }
    Ok(joints)
}

/// Adds the nearest common ancestor of several joint roots as the skeleton root (with a
/// warning, unless it is the `scene_root` added for them); roots with none are an error.
fn add_common_root(
    tree: &NodeTree,
    joints: &mut Joints,
    scene_root: Option<usize>,
    warnings: &mut Vec<String>,
) -> Result<(), ImportError> {
    let roots = &joints.roots;
    let nodes = &tree.nodes;
    let Some(lca) = common_ancestor(&tree.parent, roots) else {
        let names: Vec<String> = roots.iter().map(|&r| node_name(&nodes[r])).collect();
        return Err(ImportError::gltf(
            "skins",
            format!("the joints form {} separate trees ({}) with no common parent node", roots.len(), names.join(", ")),
        ));
    };
    let names: Vec<String> = roots.iter().map(|&r| node_name(&nodes[r])).collect();
    // The scene root added above separate trees has said so already (`add_scene_root`).
    if scene_root != Some(lca) {
        warnings.push(format!(
            "the skin's joints have {} roots ({}); their common parent node {:?} was added as the skeleton root",
            roots.len(),
            names.join(", "),
            node_name(&nodes[lca])
        ));
    }
    joints.is_joint[lca] = true;
    joints.joint_nodes.push(lca);
    joints.added_root = Some(node_name(&nodes[lca]));
    Ok(())
}

/// The skeleton as the nodes give it, one raw joint per joint node (in `joint_nodes` order),
/// with what the rest-pose choice needs beside it.
pub(super) struct RawRig {
    /// Joints named (duplicates renamed `name#2`...) with the node transforms as rest.
    pub raw: RawSkeleton,
    /// `joint_from_node` of each raw joint: the non-joint nodes above it, up to its joint parent.
    pub pre_of_raw: Vec<Mat4>,
    /// World matrix of each raw joint in the node pose.
    pub node_rest_world: Vec<Mat4>,
    /// World matrix of each raw joint in the bind pose, where a skin gives one.
    pub bind_rest_world: Vec<Option<Mat4>>,
}

/// Builds the raw skeleton from the joint nodes; `bind_world` is the bind pose of the joints that
/// have one. A repeated joint name is renamed with a warning.
pub(super) fn raw_skeleton(
    tree: &NodeTree,
    joints: &Joints,
    bind_world: &HashMap<usize, Mat4>,
    warnings: &mut Vec<String>,
) -> RawRig {
    let joint_nodes = &joints.joint_nodes;
    let node_to_raw: HashMap<usize, usize> = joint_nodes.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut names_seen: HashMap<String, usize> = HashMap::new();
    let mut raw = RawSkeleton::default();
    let mut pre_of_raw = Vec::with_capacity(joint_nodes.len());
    let mut node_rest_world = Vec::with_capacity(joint_nodes.len());
    let mut bind_rest_world = Vec::with_capacity(joint_nodes.len());
    for &n in joint_nodes {
        let jp = nearest_joint(&tree.parent, &joints.is_joint, n);
        let pre = joint_from_node(tree, n, jp);
        let name = unique_name(node_name(&tree.nodes[n]), n, &mut names_seen, warnings);
        raw.joints.push(RawJoint::new(name, jp.map(|p| node_to_raw[&p]), Transform::from_mat4(&(pre * tree.local[n]))));
        pre_of_raw.push(pre);
        node_rest_world.push(tree.world[n]);
        bind_rest_world.push(bind_world.get(&n).copied());
    }
    RawRig { raw, pre_of_raw, node_rest_world, bind_rest_world }
}

/// `joint_from_node`: the non-joint nodes between the joint parent `jp` and node `n` (or all its
/// ancestors, for a root).
fn joint_from_node(tree: &NodeTree, n: usize, jp: Option<usize>) -> Mat4 {
    let mut pre = Mat4::IDENTITY;
    let mut p = tree.parent[n];
    while let Some(x) = p {
        if Some(x) == jp {
            break;
        }
        pre = tree.local[x] * pre;
        p = tree.parent[x];
    }
    pre
}

/// `name`, or `name#k` (with a warning) when it is the k-th joint of that name.
fn unique_name(
    name: String,
    node: usize,
    names_seen: &mut HashMap<String, usize>,
    warnings: &mut Vec<String>,
) -> String {
    let count = names_seen.entry(name.clone()).or_insert(0);
    *count += 1;
    if *count > 1 {
        let new = format!("{name}#{count}");
        warnings.push(format!("nodes[{node}]: joint name {name:?} is used more than once; this one is called {new:?}"));
        return new;
    }
    name
}

/// Where each joint node landed in the sorted skeleton.
pub(super) struct JointOrder {
    /// Skeleton joint of each joint node.
    pub node_to_joint: HashMap<usize, usize>,
    /// glTF node of every skeleton joint.
    pub joint_nodes: Vec<usize>,
    /// `joint_from_node` of every skeleton joint.
    pub joint_pre: Vec<Mat4>,
}

/// Maps the raw joints (in `joint_nodes` order) to skeleton joints through `raw_to_joint`.
pub(super) fn joint_order(
    joint_nodes: &[usize],
    raw_to_joint: &[usize],
    pre_of_raw: &[Mat4],
    joint_count: usize,
) -> JointOrder {
    let node_to_joint: HashMap<usize, usize> =
        joint_nodes.iter().enumerate().map(|(i, &n)| (n, raw_to_joint[i])).collect();
    let mut joint_nodes_sorted = vec![0usize; joint_count];
    let mut joint_pre = vec![Mat4::IDENTITY; joint_count];
    for (i, &n) in joint_nodes.iter().enumerate() {
        joint_nodes_sorted[raw_to_joint[i]] = n;
        joint_pre[raw_to_joint[i]] = pre_of_raw[i];
    }
    JointOrder { node_to_joint, joint_nodes: joint_nodes_sorted, joint_pre }
}

/// The node's name, or `node{i}` when it has none (or an empty one).
pub(super) fn node_name(n: &gltf::Node) -> String {
    match n.name() {
        Some(s) if !s.is_empty() => s.to_string(),
        _ => format!("node{}", n.index()),
    }
}

/// World matrices from parents and local matrices (any node order).
fn world_matrices(parent: &[Option<usize>], local: &[Mat4]) -> Vec<Mat4> {
    let n = local.len();
    let mut world: Vec<Option<Mat4>> = vec![None; n];
    for start in 0..n {
        // Collect the chain of not-yet-computed ancestors, then fill it top-down.
        let mut chain = Vec::new();
        let mut cur = Some(start);
        while let Some(c) = cur {
            if world[c].is_some() {
                break;
            }
            chain.push(c);
            cur = parent[c];
        }
        for &c in chain.iter().rev() {
            let pw = parent[c].and_then(|p| world[p]).unwrap_or(Mat4::IDENTITY);
            world[c] = Some(pw * local[c]);
        }
    }
    world.into_iter().map(|m| m.unwrap_or(Mat4::IDENTITY)).collect()
}

/// The nearest node that is a proper ancestor of all `nodes`.
fn common_ancestor(parent: &[Option<usize>], nodes: &[usize]) -> Option<usize> {
    let ancestors = |n: usize| {
        let mut v = Vec::new();
        let mut p = parent[n];
        while let Some(x) = p {
            v.push(x);
            p = parent[x];
        }
        v
    };
    let first = ancestors(*nodes.first()?);
    first.into_iter().find(|a| nodes[1..].iter().all(|&n| ancestors(n).contains(a)))
}

/// The nearest proper ancestor of node `n` that is a joint.
pub(super) fn nearest_joint(parent: &[Option<usize>], is_joint: &[bool], n: usize) -> Option<usize> {
    let mut p = parent[n];
    while let Some(x) = p {
        if is_joint[x] {
            return Some(x);
        }
        p = parent[x];
    }
    None
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    /// Joints under separate scene roots (a skin over a body and its hair; a VRMA-like file with
    /// a lookAt node beside the hips, no skin) open with the scene as their common root: a node
    /// "scene root" above them, said once in the warnings.
    #[test]
    fn joints_under_separate_scene_roots_get_the_scene_as_their_root() {
        let ibm: Vec<u8> = [1.0f32, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
            .repeat(2)
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::Engine::encode(&base64::engine::general_purpose::STANDARD, &ibm)
        );
        let skinned = json!({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
            "nodes": [{"name": "Hips", "translation": [0, 1, 0], "children": [2]}, {"name": "Hair", "translation": [0, 1.7, 0]},
                      {"name": "Spine", "translation": [0, 0.3, 0]}],
            "skins": [{"joints": [0, 1], "inverseBindMatrices": 0}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "MAT4"}],
            "bufferViews": [{"buffer": 0, "byteLength": 128}], "buffers": [{"byteLength": 128, "uri": uri}]});
        let unskinned = json!({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 2]}],
            "nodes": [{"name": "Hips", "children": [1]}, {"name": "Spine", "translation": [0, 0.3, 0]},
                      {"name": "lookAt", "translation": [0, 1.6, 0]}]});
        for doc in [skinned, unskinned] {
            let bytes = serde_json::to_vec(&doc).unwrap();
            let im = crate::io::import(&bytes, Some(crate::Format::Gltf), "t", &|_| None).unwrap();
            let root = im.skeleton.name(0);
            assert_eq!(root, super::SCENE_ROOT, "{:?}", im.skeleton.names());
            assert!(im.skeleton.find("Hips").is_some() && im.skeleton.len() >= 3);
            let said: Vec<&String> = im.warnings.iter().filter(|w| w.contains("scene root")).collect();
            assert_eq!(said.len(), 1, "{:?}", im.warnings);
        }
    }
}
