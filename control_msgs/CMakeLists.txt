cmake_minimum_required(VERSION 3.10)
project(control_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation actionlib_msgs std_msgs trajectory_msgs)

################################################################################
## Interfaces ##
################################################################################
add_message_files(DIRECTORY msg FILES GripperCommand.msg JointTolerance.msg)
add_action_files(DIRECTORY action FILES FollowJointTrajectory.action GripperCommand.action)
generate_messages(DEPENDENCIES actionlib_msgs std_msgs trajectory_msgs)

catkin_package(CATKIN_DEPENDS message_runtime actionlib_msgs std_msgs trajectory_msgs)
