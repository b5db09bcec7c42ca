"""Bag I/O for the whole project, ROS-free (rosbags): the reader, the writer's message
builders and the one typestore (ROS 2 Jazzy) every reader and writer uses."""
