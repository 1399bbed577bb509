"""UGRID-1.0 description of the container's finite-element mesh in thermal.nc.

The heat stage solves the cup on an axisymmetric r-z mesh of biquadratic (9-node Lagrange,
scikit-fem ElementQuad2) quadrilaterals, and thermal.nc stores the temperature at the
degrees of freedom (dimension ``dof``, coordinates ``r`` and ``z``): the element vertices, edge
midpoints and centres. UGRID has no 9-node element, so the mesh written is the one whose
nodes are exactly those degrees of freedom: each element cut into its four quarters. A
field on ``dof`` is then a field on that mesh's nodes (``location = "node"``), and a reader
that interpolates bilinearly on the quarters sees the solution's values at every node.
"""

from __future__ import annotations

import numpy as np

MESH = "container_mesh"
FACE_NODES = "container_face_nodes"
FACE_DIM = "container_face"

# ElementQuad2 local dofs: 0-3 the vertices, 4-7 the midpoints of edges 01, 12, 23, 30, 8 the centre
_QUARTERS = np.array([[0, 4, 8, 7], [4, 1, 5, 8], [8, 5, 2, 6], [7, 8, 6, 3]])


def quarter_faces(doflocs: np.ndarray, element_dofs: np.ndarray) -> np.ndarray:
    """(4 n_elements, 4) dof indices of the quarters of each Q2 element, counterclockwise in (r, z)."""
    e = np.asarray(element_dofs)
    if e.shape[0] != 9:
        raise ValueError(f"element_dofs has {e.shape[0]} dofs per element: a 9-node quadrilateral has 9")
    faces = e[_QUARTERS].transpose(2, 0, 1).reshape(-1, 4)
    x, y = np.asarray(doflocs)[0][faces], np.asarray(doflocs)[1][faces]
    area2 = (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)
    faces[area2 < 0] = faces[area2 < 0][:, ::-1]
    return faces


def mesh_variables(doflocs: np.ndarray, element_dofs: np.ndarray, node_dim: str = "dof") -> dict:
    """The mesh topology variable and its face-node connectivity, as Dataset variables; the
    node coordinates are thermal.nc's ``r`` and ``z`` on ``node_dim``."""
    faces = quarter_faces(doflocs, element_dofs).astype(np.int32)
    return {
        MESH: ((), np.int32(0), {
            "cf_role": "mesh_topology", "topology_dimension": np.int32(2),
            "long_name": "container finite-element mesh in the r-z half plane: the quarters of the "
                         "biquadratic elements, whose nodes are the degrees of freedom",
            "node_coordinates": "r z", "node_dimension": node_dim,
            "face_node_connectivity": FACE_NODES, "face_dimension": FACE_DIM}),
        FACE_NODES: ((FACE_DIM, "container_face_node"), faces, {
            "cf_role": "face_node_connectivity", "start_index": np.int32(0),
            "long_name": "nodes (dof indices) of each face, counterclockwise in (r, z)"}),
    }


def on_nodes(attrs: dict) -> dict:
    """Attributes of a field at the mesh's nodes."""
    return {**attrs, "mesh": MESH, "location": "node"}
