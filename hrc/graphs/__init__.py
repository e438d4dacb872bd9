"""Subgoal graphs: the data model, files, generators, discoverable parents and metrics."""

from hrc.graphs.model import ACTION, AND, OR, GraphError, SubgoalGraph
from hrc.graphs.io import load_graph, save_graph, graph_from_json, MAX_GRAPH_FILE_BYTES
from hrc.graphs.generators import tree_graph, semi_er_graph, semi_er_probability
from hrc.graphs.discoverable import discoverable_parents
from hrc.graphs.metrics import GraphComparison, compare_graphs, shd

__all__ = [
    "ACTION", "AND", "OR", "GraphError", "SubgoalGraph",
    "load_graph", "save_graph", "graph_from_json", "MAX_GRAPH_FILE_BYTES",
    "tree_graph", "semi_er_graph", "semi_er_probability",
    "discoverable_parents", "GraphComparison", "compare_graphs", "shd",
]
