// The shipped UCS specimen of cases/ucs.toml, 60 x 120 mm centred on the origin, meshed
// by Gmsh (Delaunay) at h = 5 mm for the import test (tests/suite/gmsh.rs):
//   gmsh -2 -format msh41 ucs.geo -o ucs.msh
// (and with -bin for ucs_binary.msh). Lengths in metres.
h = 5e-3;
Point(1) = {-0.03, -0.06, 0, h};
Point(2) = {0.03, -0.06, 0, h};
Point(3) = {0.03, 0.06, 0, h};
Point(4) = {-0.03, 0.06, 0, h};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
// "default" is the case's [material]
Physical Surface("default") = {1};
// Delaunay, the family of the built-in mesher (its Ruppert refinement): Gmsh's default
// Frontal-Delaunay (6) lays a near-regular lattice whose joints line up, and its peak at
// this h came out 240 MPa against the built-in mesher's 176-199 MPa (docs/gmsh.md)
Mesh.Algorithm = 5;
