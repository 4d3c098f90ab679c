# ManiSkill's grip: the finger pads' torsional friction (PhysX patch_radius = min_patch_radius =
# 0.1 m on ManiSkill's Panda fingers) and the Franka Hand's finger colliders (four boxes; the
# rubber tip spans z 0.036-0.0545 m, 17.5 mm wide). WorldConfig fields (sim/world.h); paths are
# relative to the repository root. The experts adapt (LiftPegUpright turns the hand with the
# peg, RollBall plans its strike; all >= 95% here, docs/physics.md). The default world has the
# same fingers with a 0.02 m patch: at 0.1 the 50-iteration solve leaves a cube the closed
# gripper pushes rolling (docs/physics.md, "The grip").
#   mtpbench demos --task LiftPegUpright --measure 200 --world configs/world/maniskill_grip.yaml
finger_patch_radius: 0.1
robot_urdf: assets/robots/panda/panda_franka_fingers.urdf
