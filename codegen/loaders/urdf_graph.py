"""The graph of a parsed URDF: its one root link, the tree checks, the depth-first order.

A URDF robot is one tree of links joined by joints: exactly one root link (no joint has
it as child), no link the child of two joints (checked when parsing, by
:meth:`codegen.loaders.urdf_xml.Parser.tree`), no cycle and no part unreachable from the
root. :func:`root_link` checks the last three; each failure is one :class:`URDFError`
line naming the file and the link or joints.

Joint order: :func:`depth_first` visits the joints depth first from the root, pre-order,
the child joints of each link by name. That is Pinocchio's URDF parser's order: it walks
urdfdom's tree, whose child joints follow urdfdom's ``std::map`` of joints, sorted by the
names' bytes (Python's ``sorted`` of the same names agrees: UTF-8 keeps code-point order).
Fixed joints are visited in place, so the moving joints keep Pinocchio's order.
"""

from __future__ import annotations

from codegen import validation as v
from codegen.loaders.urdf_xml import Tree, URDFError, UrdfJoint

__all__ = ["depth_first", "root_link"]


def _error(tree: Tree, where: str, message: str) -> URDFError:
    return URDFError(f"{tree.source}: {where}: {message}")


def _cycle(tree: Tree, link: str) -> list[str]:
    """The joints of the cycle met walking up the parents from ``link`` (each link has at
    most one parent, and the walk never reaches a root), in walking order."""
    seen: dict[str, int] = {}
    walked: list[str] = []
    while link not in seen:
        seen[link] = len(walked)
        joint = tree.parent[link]
        walked.append(joint.name)
        link = joint.parent
    return walked[seen[link]:]


def _reached(tree: Tree, root: str) -> set[str]:
    reached, stack = {root}, [root]
    while stack:
        for joint in tree.children.get(stack.pop(), []):
            reached.add(joint.child)
            stack.append(joint.child)
    return reached


def root_link(tree: Tree) -> str:
    """The one root link of ``tree``, checked: one root, no cycle, every link reached.

    Raises
    ------
    URDFError
        Several roots (naming them), no root or a part not reached from the root (naming a
        link and the joints of its cycle).
    """
    roots = [n for n in tree.links if n not in tree.parent]
    if not roots:
        cycle = _cycle(tree, next(iter(tree.links)))
        raise _error(tree, f"joint {cycle[0]!r}", f"no root link (every link has a parent): "
                     f"joints {v.listing(cycle)} form a closed loop; remove one of them")
    if len(roots) > 1:
        raise _error(tree, "robot", f"several root links {v.listing(roots)}: a robot is one "
                                    "tree; connect them with joints")
    root = roots[0]
    loose = sorted(tree.links.keys() - _reached(tree, root))
    if loose:
        cycle = _cycle(tree, loose[0])
        raise _error(tree, f"link {loose[0]!r}", f"is not connected to the root link {root!r}: "
                     f"joints {v.listing(cycle)} form a closed loop; remove one of them")
    return root


def depth_first(tree: Tree, root: str) -> list[UrdfJoint]:
    """Every joint of ``tree`` (fixed ones too), depth first from ``root``, pre-order, the
    child joints of a link by name: Pinocchio's URDF order (see the module docstring)."""
    def by_name(link: str) -> list[UrdfJoint]:
        return sorted(tree.children.get(link, []), key=lambda j: j.name, reverse=True)

    order, stack = [], by_name(root)
    while stack:
        joint = stack.pop()
        order.append(joint)
        stack.extend(by_name(joint.child))
    return order
