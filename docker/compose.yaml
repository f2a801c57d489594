# The planning service beside a zenoh router: `docker compose -f docker/compose.yaml up --build`.
# PLANNER_REPLICAS planners (default 2) join the router; zenoh clients spread their queries over them.
# HTTP on localhost:8000, 8001, ... (one port per replica; docs at /docs); zenoh on tcp/localhost:7447.
services:
  zenoh:
    image: eclipse/zenoh:1.0.0
    restart: unless-stopped
    ports:
      - "7447:7447"
  planner:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: handover-planner:0.1.0
    restart: unless-stopped
    deploy:
      replicas: ${PLANNER_REPLICAS:-2}
    stop_grace_period: 10s  # above the planner's own HANDOVER_SHUTDOWN_GRACE_S
    depends_on:
      - zenoh
    environment:
      HANDOVER_COMPUTE_WORKERS: "2"
      HANDOVER_LIMITS_MAX_CANDIDATES: "500000"
      HANDOVER_LIMITS_MAX_HUMAN_IK_TARGETS: "2000000"
      HANDOVER_COMPUTE_PLAN_TIME_BUDGET_S: "30"
      # The planner joins the router as a zenoh client.
      HANDOVER_ZENOH_ENABLED: "1"
      HANDOVER_ZENOH_MODE: client
      HANDOVER_ZENOH_CONNECT: tcp/zenoh:7447
      HANDOVER_SHUTDOWN_GRACE_S: "8"
    ports:
      - "8000-8009:8000"
