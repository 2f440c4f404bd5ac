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
    flush_interval: 0.25      # s between flushes; bounds what a SIGKILL loses (docs/bags.md)
    discovery_period: 0.25    # s between scans for new topics
    fsync: true               # fsync after every flush (survives power loss)
    queue_depth: 5000         # per topic, while the intake is behind (Fast DDS keeps ≤ 5000)
