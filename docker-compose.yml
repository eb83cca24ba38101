# The planner service stack in containers: the same processes `pigi up` runs locally
# (services/stack/commands.py; tests/services/test_stack.py checks the commands match).
#   docker compose up --build                      # planner API on http://localhost:8002
#   docker compose up --scale planner-worker=8     # more workers on the same queue
# The scorer needs a checkpoint at ./models/fridges.pt (mounted read-only).
# Only the planner API's port is published; the others talk on the compose network.
# PIGI_API_TOKEN (optional): when set, every service requires it as a bearer token on all
# but /healthz and /readyz, and passes it on (workers -> scorer -> renderer):
#   PIGI_API_TOKEN=$(openssl rand -hex 32) docker compose up
# Commands are written as JSON arrays, one line each, so the test can read them without YAML.

x-pigi: &pigi
  build: .
  image: pigi:latest
  restart: unless-stopped
  environment: &env
    PIGI_REDIS_URL: redis://redis:6379/0
    PIGI_PLANNER_SCORER_URL: http://scorer:8004
    PIGI_PLANNER_RENDERER_URL: http://renderer:8003  # the API's replays (GET /v1/jobs/{id}/replay.gif)
    PIGI_API_TOKEN: ${PIGI_API_TOKEN:-}  # unset: "" (no token required)
    OMP_NUM_THREADS: "1"

services:
  redis:
    image: redis:7-alpine
    restart: unless-stopped
    # Persistence on: queued jobs, results and failures survive a Redis restart.
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--save", "60", "1"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      retries: 10

  renderer:
    <<: *pigi
    command: ["python", "-m", "services.stack", "renderer", "--host", "0.0.0.0", "--port", "8003"]
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8003/healthz').raise_for_status()"]
      interval: 5s
      retries: 20

  scorer:
    <<: *pigi
    command: ["python", "-m", "services.stack", "scorer", "--host", "0.0.0.0", "--port", "8004", "--model", "models/fridges.pt", "--renderer-url", "http://renderer:8003"]
    volumes:
      - ./models:/app/models:ro
    depends_on:
      renderer:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8004/readyz').raise_for_status()"]
      interval: 5s
      retries: 30

  planner-api:
    <<: *pigi
    command: ["python", "-m", "services.stack", "planner", "--host", "0.0.0.0", "--port", "8002"]
    ports:
      - "8002:8002"
    depends_on:
      redis:
        condition: service_healthy
      renderer:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8002/readyz').raise_for_status()"]
      interval: 5s
      retries: 20

  planner-worker:
    <<: *pigi
    command: ["python", "-m", "services.stack", "worker", "--queue", "planner"]
    # SIGTERM: rq's warm shutdown lets the current job finish; give it time.
    stop_grace_period: 120s
    deploy:
      replicas: 2
    depends_on:
      redis:
        condition: service_healthy
      scorer:
        condition: service_started

volumes:
  redis-data:
