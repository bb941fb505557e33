"""Descriptions of what to simulate: materials, lattice, random field, hex meshes and their
element data, boundary conditions and ramps, rigid bodies in contact, the tie, and
:func:`assemble` -> :class:`Model`."""

from ldem.model.assemble import LatticePart, Model, Parts, assemble
from ldem.model.bars import BarSet, lattice_bars
from ldem.model.boundary import AXES, BoundaryConditions, Box, Constraint, Force, Gauge, LoadMeasure, Ramp
from ldem.model.contact import Contact, Cylinder, Pad, Penalty, RigidBody, RigidMotion
from ldem.model.elements import HexSet
from ldem.model.formulation import ElementSpec
from ldem.model.lattice import Lattice, cubic_lattice
from ldem.model.materials import BarLaw, Calibration, Material, calibrate, preset
from ldem.model.mesh import HexMesh, structured_hex_mesh
from ldem.model.tie import Tie

__all__ = ["AXES", "BarLaw", "BarSet", "BoundaryConditions", "Box", "Calibration", "Constraint", "Contact",
           "Cylinder", "ElementSpec", "Force", "Gauge", "HexMesh", "HexSet", "Lattice", "LatticePart", "LoadMeasure",
           "Material", "Model", "Pad", "Parts", "Penalty", "Ramp", "RigidBody", "RigidMotion", "Tie", "assemble",
           "calibrate", "cubic_lattice", "lattice_bars", "preset", "structured_hex_mesh"]
