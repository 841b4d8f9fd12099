# A scene obstacle for rrl_node's collision checks (topic collision_object): the primitive part of
# moveit_msgs/CollisionObject, field for field, so a bridge from MoveIt's planning scene copies them.
# rrl_node keeps the latest primitives of each id; REMOVE drops them.

byte ADD=0
byte REMOVE=1

std_msgs/Header header                    # frame_id: the frame of the poses, the base or any frame of the chain ('' = base)
string id                                 # the object's name; a later ADD of the same id replaces it
shape_msgs/SolidPrimitive[] primitives    # BOX (x, y, z sizes), SPHERE (radius), CYLINDER (height, radius); m
geometry_msgs/Pose[] primitive_poses      # the pose of each primitive's centre, one per primitive
byte operation                            # ADD or REMOVE
