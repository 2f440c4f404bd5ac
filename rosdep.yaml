# rosdep keys for the Python libraries our package.xml files name that rosdistro's
# rosdep/python.yaml does not define. Add this source once, then rosdep resolves every key:
#
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-bicopter.list
#   rosdep update && rosdep install --from-paths src --ignore-src -y
#
# pip keys follow rosdistro's naming (python3-<pypi name>-pip).
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-vqf-pip:
  debian:
    pip:
      packages: [vqf]
  ubuntu:
    pip:
      packages: [vqf]
python3-cmaes-pip:
  debian:
    pip:
      packages: [cmaes]
  ubuntu:
    pip:
      packages: [cmaes]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-numba-pip:
  debian:
    pip:
      packages: [numba]
  ubuntu:
    pip:
      packages: [numba]
python3-optuna-pip:
  debian:
    pip:
      packages: [optuna]
  ubuntu:
    pip:
      packages: [optuna]
python3-ray-pip:
  debian:
    pip:
      packages: [ray]
  ubuntu:
    pip:
      packages: [ray]
python3-tqdm-pip:
  debian:
    pip:
      packages: [tqdm]
  ubuntu:
    pip:
      packages: [tqdm]
