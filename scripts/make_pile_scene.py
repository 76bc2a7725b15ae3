#!/usr/bin/env python3
"""Writes scenes/pile.scn: 64 objects of four kinds, 16 of each, dropped from a 4 x 4 x 4 lattice
into an open box of five fixed triangle walls, with the DirectSAP broad phase. The kinds cycle
through the lattice so that every layer mixes them; the turns come from a fixed seed, so the
file is the same on every run.

    scripts/make_pile_scene.py > scenes/pile.scn
"""
import random
import sys

SIZE = 0.6  # edge of every object
HALF = SIZE / 2
BOX = 3.0  # the box's inner half width (x and z)
WALL = 4.0  # the walls' height
SPACING = 1.3
SOLVER = ('<EulerImplicitSolver rayleighStiffness="0.05" rayleighMass="1.5"/>'
          '<CGLinearSolver iterations="25" tolerance="1e-6" threshold="1e-12"/>')


def cube_points(h: float) -> str:
    pts = [(x, y, z) for z in (-h, h) for y in (-h, h) for x in (-h, h)]
    return "  ".join(f"{x:g} {y:g} {z:g}" for x, y, z in pts)


# Points k = x + 2 y + 4 z of cube_points, faces wound outwards.
CUBE_TRIANGLES = "0 2 1  1 2 3  4 5 6  5 7 6  0 1 4  1 5 4  2 6 3  3 6 7  0 4 2  2 4 6  1 3 5  3 7 5"
CUBE_HEXA = "0 1 3 2 4 5 7 6"
CUBE_TETRAS = "0 1 2 4  1 3 2 7  1 4 5 7  2 4 7 6  1 2 4 7"


def rigid_cube(name: str, at: str, turn: str) -> str:
    # mass 1, inertia per unit mass of a SIZE box: SIZE^2 / 6
    i = SIZE * SIZE / 6
    return (f'    <Node name="{name}">\n        {SOLVER}\n'
            f'        <MechanicalObject name="frame" template="Rigid3" position="0 0 0  0 0 0 1" translation="{at}" rotation="{turn}"/>\n'
            f'        <UniformMass vertexMass="1 1 [{i:.5g} 0 0,0 {i:.5g} 0,0 0 {i:.5g}]"/>\n'
            f'        <Node name="surface">\n'
            f'            <MechanicalObject name="points" position="{cube_points(HALF)}"/>\n'
            f'            <MeshTopology triangles="{CUBE_TRIANGLES}"/>\n'
            f'            <TriangleCollisionModel contactStiffness="10"/>\n'
            f'            <PointCollisionModel contactStiffness="10"/>\n'
            f'            <RigidMapping/>\n'
            f'        </Node>\n    </Node>\n')


def rigid_sphere(name: str, at: str) -> str:
    # mass 1, inertia per unit mass of a solid ball: 2 r^2 / 5
    i = 2 * HALF * HALF / 5
    return (f'    <Node name="{name}">\n        {SOLVER}\n'
            f'        <MechanicalObject name="frame" template="Rigid3" position="0 0 0  0 0 0 1" translation="{at}"/>\n'
            f'        <UniformMass vertexMass="1 1 [{i:.5g} 0 0,0 {i:.5g} 0,0 0 {i:.5g}]"/>\n'
            f'        <Node name="surface">\n'
            f'            <MechanicalObject name="centre" position="0 0 0"/>\n'
            f'            <SphereCollisionModel radius="{HALF:g}" contactStiffness="10"/>\n'
            f'            <RigidMapping/>\n'
            f'        </Node>\n    </Node>\n')


def spring_cube(name: str, at: str, turn: str) -> str:
    r = 0.1
    return (f'    <Node name="{name}">\n        {SOLVER}\n'
            f'        <MechanicalObject name="points" position="{cube_points(HALF - r)}" translation="{at}" rotation="{turn}"/>\n'
            f'        <MeshTopology hexas="{CUBE_HEXA}"/>\n'
            f'        <UniformMass totalMass="1"/>\n'
            f'        <MeshSpringForceField stiffness="300" damping="2"/>\n'
            f'        <SphereCollisionModel radius="{r:g}" contactStiffness="10"/>\n    </Node>\n')


def fem_cube(name: str, at: str, turn: str) -> str:
    return (f'    <Node name="{name}">\n        {SOLVER}\n'
            f'        <MechanicalObject name="points" position="{cube_points(HALF)}" translation="{at}" rotation="{turn}"/>\n'
            f'        <MeshTopology tetrahedra="{CUBE_TETRAS}" triangles="{CUBE_TRIANGLES}"/>\n'
            f'        <UniformMass totalMass="1"/>\n'
            f'        <TetrahedronFEMForceField youngModulus="3000" poissonRatio="0.3" method="large"/>\n'
            f'        <TriangleCollisionModel contactStiffness="10"/>\n'
            f'        <PointCollisionModel contactStiffness="10"/>\n    </Node>\n')


def wall(name: str, corners: list) -> str:
    pts = "  ".join(f"{x:g} {y:g} {z:g}" for x, y, z in corners)
    return (f'        <Node name="{name}">\n'
            f'            <MechanicalObject name="points" position="{pts}"/>\n'
            f'            <MeshTopology triangles="0 1 2  0 2 3"/>\n'
            f'            <TriangleCollisionModel moving="0" simulated="0" contactStiffness="40"/>\n'
            f'        </Node>\n')


def main() -> None:
    rng = random.Random(2026)
    out = sys.stdout
    out.write('<?xml version="1.0"?>\n')
    out.write('''<!-- settee's own scene, written by scripts/make_pile_scene.py: 64 objects of four kinds, 16 of
     each, dropped from a 4 x 4 x 4 lattice (1.3 apart, the lowest layer 1 above the floor) into
     an open box of five fixed walls (two triangles each; 6 x 6 inside, 4 high):
       rigid cube    a Rigid3 frame carrying a 0.6 box surface (triangles and points, RigidMapping)
       rigid ball    a Rigid3 frame carrying one sphere of radius 0.3
       spring cube   8 points on the springs of a hexahedron, colliding as spheres of radius 0.1
       FEM cube      5 corotational tetrahedra, their 12 surface triangles and 8 points
     Each object has its own implicit solver, slowed by Rayleigh damping (rayleighMass 1.5); the
     walls are not simulated, so their contacts are part of each object's solve, and contacts
     between objects are explicit forces before the solves. There is no friction: after 5 s most
     objects rest, a few keep sliding or rocking. The broad phase is DirectSAP: 101 collision
     models, 3856 model pairs, of which the sweep keeps those that are near. usePointPoint is
     off (the corners of two cubes are not a contact worth having). The turns come from the
     script's fixed seed.
     build/bin/settee run scenes/pile.scn --steps 600 --threads 2 -->
''')
    out.write('<Node name="root" dt="0.01" gravity="0 -9.81 0">\n')
    out.write('    <CollisionPipeline/>\n    <DirectSAP/>\n    <BVHNarrowPhase/>\n')
    out.write('    <MinProximityIntersection alarmDistance="0.15" contactDistance="0.1" usePointPoint="0" useLineLine="0"/>\n')
    out.write('    <CollisionResponse response="PenalityContactForceField"/>\n')
    out.write('    <Node name="box">\n')
    b, h = BOX, WALL
    out.write(wall("floor", [(-b, 0, -b), (-b, 0, b), (b, 0, b), (b, 0, -b)]))
    out.write(wall("left", [(-b, 0, -b), (-b, h, -b), (-b, h, b), (-b, 0, b)]))
    out.write(wall("right", [(b, 0, -b), (b, 0, b), (b, h, b), (b, h, -b)]))
    out.write(wall("back", [(-b, 0, -b), (b, 0, -b), (b, h, -b), (-b, h, -b)]))
    out.write(wall("front", [(-b, 0, b), (-b, h, b), (b, h, b), (b, 0, b)]))
    out.write('    </Node>\n')
    k = 0
    for j in range(4):
        for kz in range(4):
            for ix in range(4):
                # every layer shifted a little, so that nothing lands exactly on what is below
                x = (ix - 1.5) * SPACING + 0.15 * (j % 2)
                z = (kz - 1.5) * SPACING - 0.1 * (j % 2)
                y = 1.0 + j * SPACING
                at = f"{x:.4g} {y:.4g} {z:.4g}"
                turn = f"{rng.uniform(0, 90):.1f} {rng.uniform(0, 90):.1f} {rng.uniform(0, 90):.1f}"
                kind = (ix + kz + j) % 4
                name = f"o{k}"
                if kind == 0:
                    out.write(rigid_cube(name, at, turn))
                elif kind == 1:
                    out.write(rigid_sphere(name, at))
                elif kind == 2:
                    out.write(spring_cube(name, at, turn))
                else:
                    out.write(fem_cube(name, at, turn))
                k += 1
    out.write('</Node>\n')


if __name__ == "__main__":
    main()
