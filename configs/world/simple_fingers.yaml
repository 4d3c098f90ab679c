# The simple fingers: no torsional friction on the finger pads and one box per finger
# (assets/robots/panda/panda.urdf, named by ""). The default world until the grip
# (docs/physics.md, "The grip") became the default; results/table1..3 were made in it, and
# their suites name it so that their records stay theirs.
#   mtpbench demos --task LiftPegUpright --measure 200 --world configs/world/simple_fingers.yaml
finger_patch_radius: 0
robot_urdf: ""
