"""What a traffic engineer reads off the twin: turning movements, queues and speeds, from the tracks and from SUMO."""
