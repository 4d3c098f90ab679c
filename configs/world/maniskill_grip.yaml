# ManiSkill's grip: the finger pads' torsional friction (PhysX patch_radius = min_patch_radius =
# 0.1 m on ManiSkill's Panda fingers) and the Franka Hand's finger colliders (four boxes; the
# rubber tip spans z 0.036-0.0545 m, 17.5 mm wide). WorldConfig fields (sim/world.h); paths are
# relative to the repository root. Not the default: LiftPegUpright's expert tilts the peg by
# letting it pivot in the fingers, which this grip does not allow (docs/physics.md).
#   mtpbench demos --task LiftPegUpright --measure 200 --world configs/world/maniskill_grip.yaml
finger_patch_radius: 0.1
robot_urdf: assets/robots/panda/panda_franka_fingers.urdf
