"""ROS 2 over rmw_zenoh: btfleet's second vocabulary beside its own keys (design note 9).

``names`` holds rmw_zenoh's wire conventions (pure Python), ``messages`` the ROS 2 messages with their
CDR and RIHS01 hashes (``rosbags``, imported only by the ROS 2 side), ``graph`` the nodes, publishers and
subscriptions on a Zenoh session. Importing this package imports none of them.
"""
