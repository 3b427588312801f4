"""The ROS 2 glue over the core: topics and QoS, message conversions and the CDR fast
path, parameter declaration, node main, the Fast DDS profile, ROS_DOMAIN_ID checks."""
