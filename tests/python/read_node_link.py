"""Reads manigraph's node-link JSON files with networkx, as a Python user would.

Usage: read_node_link.py INDEX_JSON
Prints one JSON line: {"networkx": version, "graphs": [{"file", "nodes", "edges",
"relations", "classes"}...]} computed by networkx from each file listed in the index.
"""

import json
import pathlib
import sys

import networkx as nx


def main() -> int:
    index_path = pathlib.Path(sys.argv[1])
    index = json.loads(index_path.read_text())
    summaries = []
    for entry in index["graphs"]:
        data = json.loads((index_path.parent / entry["file"]).read_text())
        graph = nx.node_link_graph(data)  # default arguments on purpose
        if not isinstance(graph, nx.DiGraph) or graph.is_multigraph():
            raise SystemExit(f"{entry['file']}: expected a DiGraph, got {type(graph).__name__}")
        summaries.append(
            {
                "file": entry["file"],
                "nodes": graph.number_of_nodes(),
                "edges": graph.number_of_edges(),
                "relations": sorted(
                    {r for _, _, rels in graph.edges(data="relations") for r in rels}
                ),
                "classes": sorted({c for _, c in graph.nodes(data="class")}),
                "label": graph.graph.get("label"),
            }
        )
    print(json.dumps({"networkx": nx.__version__, "graphs": summaries}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
