"""Save and load world models as GraphML (Gephi, Cytoscape and networkx open it; never pickle)."""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path
from xml.etree.ElementTree import ParseError
from xml.parsers import expat

import networkx as nx

from xar_pipeline._files import read_bounded, write_atomic
from xar_pipeline.errors import RunFolderError, clipped, shown
from xar_pipeline.types import State, WorldModel
from xar_pipeline.world_model.build import n_transitions
from xar_pipeline.world_model.compare import compare_world_models

#: The largest GraphML file read, about 450,000 transitions (a 7x7 room's ideal model is 216 KB):
#: networkx holds the whole document in memory.
MAX_BYTES = 100_000_000
#: A node id: integers joined by commas, each bounded before int() (which refuses more than
#: 4,300 digits with a ValueError).
_STATE_ID = re.compile(r"-?[0-9]{1,9}(?:,-?[0-9]{1,9})*")
#: What networkx's GraphML reader raises on a malformed document besides its own errors: a
#: value of the wrong type, a missing attribute (None.get), a key it does not know, group nodes
#: nested too deep for its recursion.
_READ_ERRORS = (ParseError, expat.ExpatError, nx.NetworkXError, ValueError, KeyError, TypeError,
                AttributeError, RecursionError)


def state_id(state: State) -> str:
    """The GraphML node id of a state: its integers joined by commas, e.g. ``"1,2,0,0,0"``."""
    return ",".join(str(v) for v in state)


def parse_state_id(node_id: str) -> State:
    return tuple(int(v) for v in node_id.split(","))


def save_world_model(graph: WorldModel, path: str | Path) -> Path:
    """Write ``graph`` to ``path`` as GraphML, atomically. Edge ids are the action names."""
    relabelled = nx.relabel_nodes(graph, state_id, copy=True)
    return write_atomic(path, lambda tmp: nx.write_graphml(relabelled, tmp))


def load_world_model(path: str | Path) -> WorldModel:
    """Read a world model written by :func:`save_world_model`; nodes become state tuples again.

    Raises
    ------
    RunFolderError
        If the file is missing or is not a world model GraphML file.
    """
    path = Path(path)
    data = read_bounded(path, MAX_BYTES, RunFolderError, "world model file",
                        "a world model GraphML file")
    try:
        _refuse_doctype(path, data)
        # networkx warns of GraphML features it ignores (ports, untyped keys); the checks
        # below decide whether the file is a world model
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            graph = nx.read_graphml(io.BytesIO(data), force_multigraph=True, edge_key_type=str)
    except _READ_ERRORS as exc:
        raise RunFolderError(f"{path}: not a readable world model GraphML file "
                             f"({clipped(str(exc))}); delete it and run again to rebuild it"
                             ) from None
    _check_world_model(path, graph)
    graph = nx.relabel_nodes(graph, parse_state_id, copy=True)
    # networkx's reader adds these GraphML bookkeeping entries; they were not in the model.
    graph.graph.pop("node_default", None)
    graph.graph.pop("edge_default", None)
    return graph


def _refuse_doctype(path: Path, data: bytes) -> None:
    """Refuse a document type declaration, which is where XML entities are declared: xar's
    GraphML has none, so no entity is ever expanded, whatever the expat version (2.4 and
    later stop a "billion laughs" expansion with an error; older ones expand it)."""
    def refuse(name, *_):
        raise RunFolderError(f"{path}: a document type declaration (<!DOCTYPE {clipped(name)} "
                             "...>); allowed: GraphML without one (entities are not expanded)")

    parser = expat.ParserCreate()
    parser.StartDoctypeDeclHandler = refuse
    parser.Parse(data, True)  # a malformed document raises ExpatError, naming line and column


def _check_world_model(path: Path, graph: nx.MultiGraph) -> None:
    """What the rest of xar relies on: a directed graph, states as node ids, actions as keys."""
    if not graph.is_directed():
        raise RunFolderError(f"{path}: an undirected graph; allowed: a directed one (<graph "
                             "edgedefault=\"directed\">), as save_world_model writes")
    for node in graph.nodes:
        if not _STATE_ID.fullmatch(node):
            # networkx names a missing id "None"
            hint = (" (a node without id, or an edge without source or target)"
                    if node == "None" else "")
            raise RunFolderError(f"{path}: node id {shown(node)}{hint}: not a state; allowed: "
                                 "integers of up to 9 digits joined by commas, e.g. '1,2,0,0,0'")
    for source, target, key in graph.edges(keys=True):
        if not isinstance(key, str) or not key:
            raise RunFolderError(f"{path}: edge {shown(source)} -> {shown(target)}: no id; "
                                 "allowed: the action's name as the edge's id (<edge "
                                 "id=\"left\" ...>)")


def save_world_models(learned: WorldModel, ideal: WorldModel, out: str | Path, prefix: str
                      ) -> dict:
    """Save a learned and an ideal world model as ``out/world_models/<prefix>_<kind>.graphml``
    and return their ``results.json`` entry: sizes, paths (relative to the run folder
    ``out``), how much of the ideal model the experience covers, and how many transitions
    differ."""
    out = Path(out)
    entry: dict = {}
    for kind, graph in (("learned", learned), ("ideal", ideal)):
        path = save_world_model(graph, out / "world_models" / f"{prefix}_{kind}.graphml")
        entry[kind] = {"nodes": graph.number_of_nodes(), "edges": graph.number_of_edges(),
                       "path": str(path.relative_to(out))}
    entry["learned"]["transitions"] = n_transitions(learned)
    entry["edge_coverage"] = learned.number_of_edges() / ideal.number_of_edges()
    entry["n_differences"] = len(compare_world_models(learned, ideal))
    return entry
