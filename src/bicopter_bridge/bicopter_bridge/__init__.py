"""MSP serial bridge to MultiWii/Betaflight boards, a virtual MultiWii 2.4 board, rosbag2 recorder and replay; nodes serial_bridge, recorder, replay and the virtual_board process."""
