"""No import circle among mtbsim's modules (issue 18: plots -> result -> plots and
simulate.plant <-> simulate.runs were circles); lazy imports inside functions count."""

import grimp


def strongly_connected(graph: grimp.ImportGraph) -> list[list[str]]:
    """The import circles: strongly connected sets of more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(root):
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(
                        graph.find_modules_directly_imported_by(child)))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                ring = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    ring.append(m)
                    if m == node:
                        break
                if len(ring) > 1:
                    out.append(sorted(ring))

    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return out


def test_the_finder_sees_a_circle():
    graph = grimp.ImportGraph()
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")):
        graph.add_import(importer=a, imported=b)
    assert strongly_connected(graph) == [["p.a", "p.b", "p.c"]]


def test_no_module_of_mtbsim_is_in_an_import_circle():
    graph = grimp.build_graph("mtbsim", cache_dir=None, exclude_type_checking_imports=True)
    assert strongly_connected(graph) == []
