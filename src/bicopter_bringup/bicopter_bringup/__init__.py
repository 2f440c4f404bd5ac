"""Launch profiles, shared configuration and the launcher (``bicopter launch``, the ros2 launch
files)."""
