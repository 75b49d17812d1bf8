"""The RRT's search tree: node poses in one growing array (for the nearest-neighbour query), each node's
parent and the checked poses of the edge that reached it, and the path back to the root."""

from __future__ import annotations

import numpy as np


class SearchTree:
    """Nodes (poses), parents, and for each node the checked (pose, info) list of the edge into it."""

    def __init__(self, root: np.ndarray, info, forward: bool = True):
        self.forward = forward  # False: its edges are executed from child to parent (a goal tree)
        self.nodes = np.zeros((256, 7))
        self.nodes[0] = root
        self.parents = [-1]
        self.edges = [[(root.copy(), info)]]
        self.count = 1

    def add(self, pose: np.ndarray, parent: int, edge: list) -> int:
        if self.count == len(self.nodes):
            self.nodes = np.vstack([self.nodes, np.zeros_like(self.nodes)])
        self.nodes[self.count] = pose
        self.parents.append(parent)
        self.edges.append(edge)
        self.count += 1
        return self.count - 1

    def chain(self, node: int) -> list[int]:
        """Node indices root -> node."""
        out = []
        while node >= 0:
            out.append(node)
            node = self.parents[node]
        return out[::-1]

    def segments_from_root(self, node: int) -> list[list]:
        return [self.edges[i] for i in self.chain(node)]

    def segments_to_root(self, node: int) -> list[list]:
        """The checked poses from ``node`` back to the root, edge by edge (each edge reversed)."""
        chain = self.chain(node)[::-1]  # node ... root
        segments = []
        for child, parent in zip(chain[:-1], chain[1:]):
            edge = self.edges[child]
            parent_entry = self.edges[parent][-1]
            segments.append(list(reversed(edge[:-1])) + [parent_entry])
        return segments

