// Gallery (docs/gallery.md): a granite block, 50 x 100 mm, with a stiff circular
// inclusion and an arc-shaped closed flaw, drawn and meshed in Gmsh; the case
// inclusion_gmsh.toml runs on the mesh it writes:
//   gmsh -2 -format msh41 inclusion_gmsh.geo -o inclusion_gmsh.msh
// (analysis/tests/test_gmsh.py meshes it again with the gmsh wheel and runs fdem on it).
// Lengths in metres.
W = 0.05; H = 0.10;
h = 1.5e-3;     // element size in the block
hf = 0.75e-3;   // element size along the flaw (a Threshold field below)

// the block
Point(1) = {-W/2, -H/2, 0, h};
Point(2) = {W/2, -H/2, 0, h};
Point(3) = {W/2, H/2, 0, h};
Point(4) = {-W/2, H/2, 0, h};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};

// the inclusion: a circle of radius 8 mm about (-10, 25) mm
xc = -0.010; yc = 0.025; r = 0.008;
Point(5) = {xc, yc, 0, h};
Point(6) = {xc + r, yc, 0, h};
Point(7) = {xc, yc + r, 0, h};
Point(8) = {xc - r, yc, 0, h};
Point(9) = {xc, yc - r, 0, h};
Circle(5) = {6, 5, 7};
Circle(6) = {7, 5, 8};
Circle(7) = {8, 5, 9};
Circle(8) = {9, 5, 6};
Curve Loop(2) = {5, 6, 7, 8};

// the flaw: an arc of radius 20 mm about (0, -35) mm, from 45 to 135 degrees (a chord of
// 28.3 mm, its crown at (0, -15) mm)
R = 0.020; yf = -0.035;
Point(10) = {0, yf, 0, hf};
Point(11) = {R * Cos(Pi / 4), yf + R * Sin(Pi / 4), 0, hf};
Point(12) = {-R * Cos(Pi / 4), yf + R * Sin(Pi / 4), 0, hf};
Circle(9) = {11, 10, 12};

Plane Surface(1) = {1, 2};   // the block less the inclusion
Plane Surface(2) = {2};      // the inclusion
Curve{9} In Surface{1};      // the flaw's edges are edges of the mesh, nodes shared

// physical names: surfaces name the case's materials ("default" is [material]), a curve
// named flaw* is a closed flaw
Physical Surface("default") = {1};
Physical Surface("inclusion") = {2};
Physical Curve("flaw") = {9};

// finer along the flaw: hf within 2 mm of it, growing to h at 10 mm
Field[1] = Distance;
Field[1].CurvesList = {9};
Field[1].Sampling = 200;
Field[2] = Threshold;
Field[2].InField = 1;
Field[2].SizeMin = hf;
Field[2].SizeMax = h;
Field[2].DistMin = 0.002;
Field[2].DistMax = 0.010;
Background Field = 2;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
// Delaunay: the family of the built-in mesher (tests/meshes/ucs.geo says why)
Mesh.Algorithm = 5;
