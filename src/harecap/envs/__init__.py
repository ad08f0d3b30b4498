"""Text environments: the Robotouille engine and the ALFWorld adapter."""
