"""Launch profiles, shared configuration and the bicopter command-line tool."""
