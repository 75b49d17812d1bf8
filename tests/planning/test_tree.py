"""The RRT's search tree: growth past its first array, the chain to the root, and edges in execution order."""

import numpy as np

from mjcplan.planning.tree import SearchTree


def pose(x):
    return np.array([x, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def grow(count):
    tree = SearchTree(pose(0.0), "root")
    for k in range(1, count):  # a chain 0 - 1 - 2 - ..., each edge one intermediate pose and the node
        tree.add(pose(k), k - 1, [(pose(k - 0.5), f"mid{k}"), (pose(k), f"node{k}")])
    return tree


def test_the_tree_grows_past_its_first_array_and_keeps_every_node():
    tree = grow(300)
    assert tree.count == 300 and len(tree.nodes) >= 300
    assert np.array_equal(tree.nodes[:300, 0], np.arange(300.0))
    assert tree.chain(299) == list(range(300)) and tree.chain(0) == [0]


def test_segments_from_the_root_run_forward_and_to_the_root_backward():
    tree = grow(4)
    forward = [info for segment in tree.segments_from_root(3) for _, info in segment]
    assert forward == ["root", "mid1", "node1", "mid2", "node2", "mid3", "node3"]
    backward = [info for segment in tree.segments_to_root(3) for _, info in segment]
    assert backward == ["mid3", "node2", "mid2", "node1", "mid1", "root"]
