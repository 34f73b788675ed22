# hexapod-cpg: control server + simulator, dashboard on http://127.0.0.1:8000/,
# 3D view on http://127.0.0.1:8080/.
#
#   HEXAPOD_TOKEN=$(openssl rand -hex 16) docker compose up --build
#
# The real robot instead (MBoard on a serial port, amosii.md §8):
#
#   HEXAPOD_TOKEN=... HEXAPOD_DEVICE=/dev/ttyUSB0 docker compose --profile robot up --build robot
#
# Inside the container the server binds 0.0.0.0 (else the published ports reach nothing), so
# every mutation needs the token; the ports are published on the host's loopback only.
# Publish them elsewhere ("8000:8000") only on a network you trust.

services:
  sim:
    build: .
    image: hexapod-cpg:latest
    command:
      - serve
      - --backend=sim
      - --host=0.0.0.0
      - --port=8000
      - --viser-port=8080
      - --viser-host=0.0.0.0
      - --data-dir=/data
      - "--token=${HEXAPOD_TOKEN:?set HEXAPOD_TOKEN, the server binds 0.0.0.0 in the container}"
    ports:
      - "127.0.0.1:8000:8000"
      - "127.0.0.1:8080:8080"
    volumes:
      - hexapod-data:/data
    restart: unless-stopped

  robot:
    profiles: [robot]
    build: .
    image: hexapod-cpg:latest
    command:
      - serve
      - --backend=mboard
      - --device=/dev/ttyMBOARD
      - --host=0.0.0.0
      - --port=8000
      - --viser-port=8080
      - --viser-host=0.0.0.0
      - --data-dir=/data
      - "--token=${HEXAPOD_TOKEN:?set HEXAPOD_TOKEN, the server binds 0.0.0.0 in the container}"
    devices:
      - "${HEXAPOD_DEVICE:-/dev/ttyUSB0}:/dev/ttyMBOARD"
    # The control loop runs real-time (SCHED_FIFO) and the server at a raised priority
    # where allowed (docs/real-robot.md, "Rates").
    cap_add: [SYS_NICE]
    ports:
      - "127.0.0.1:8000:8000"
      - "127.0.0.1:8080:8080"
    volumes:
      - hexapod-data:/data
    restart: unless-stopped

volumes:
  hexapod-data:
