# Defaults of the recorder node (bicopter_bags recorder). See docs/bags.md.
recorder:
  ros__parameters:
    output_dir: bags          # each bag is a directory inside this one
    bag_name: ''              # '' = bicopter_<UTC date-time>
    storage: mcap             # mcap | sqlite3
    topics: ['']              # exact names; [''] = every topic (unless regex is set)
    regex: ''
    exclude: ''
    include_hidden: false
    autostart: true
    flush_interval: 0.5       # s; a SIGKILL loses at most this much
    discovery_period: 0.25    # s between scans for new topics
    fsync: true
    queue_depth: 1000
