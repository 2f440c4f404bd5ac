# Defaults of the replay node (bicopter_bags replay). See docs/bags.md.
replay:
  ros__parameters:
    bag: ''                        # bag directory, .mcap or .db3 (required)
    rate: 1.0                      # playback speed factor
    start_offset: 0.0              # s skipped from the bag's start
    topics: ['']                   # [''] = every topic
    loop: false
    clock: true                    # publish /clock from the bag time
    clock_frequency: 100.0         # Hz
    include_recorded_clock: false  # a recorded /clock is left out unless asked
    delay: 1.0                     # s for discovery before playing
    wait_for_subscribers: 0        # then wait for this many subscribers on every replayed topic
    exit_when_done: true
