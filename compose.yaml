# The dashboard plus a Dask scheduler and two workers, all from the one image, sharing
# one disk cache (docs/container.md):
#   docker compose up --build         # or: podman-compose up
#   open http://localhost:5006/
#   docker compose exec app transzone sweep \
#     --x lt=0.1:10:12 --y v-ratio=0.13:1.1:12 --out /data/cache/sweep.nc
#
# The scheduler's address reaches the app as TRANSZONE_SCHEDULER, the default of
# `transzone sweep --scheduler`, so sweeps started in the app (and the cells of the
# dashboard's Sweeps tab) run on the workers; the dashboard's single solves stay in
# the app container. The workers import the same installed package as the app (a Dask
# requirement: the task functions are in `cache.sweep`, the versions must match), and
# write into the same cache volume, so a case a sweep has computed is a cache hit in
# the dashboard.
name: transzone

x-transzone: &transzone
  build: .
  image: transzone:latest
  volumes:
    - cache:/data/cache
  environment: &environment
    TRANSZONE_CACHE_DIR: /data/cache
    TRANSZONE_CACHE_SIZE_MB: "4096"
    TRANSZONE_CACHE_RESULTS_MB: "1024"

services:
  app:
    <<: *transzone
    ports:
      - "5006:5006"
    environment:
      <<: *environment
      # the host:port the students type in their browsers (comma-separated, or *)
      TRANSZONE_ALLOW_WEBSOCKET_ORIGIN: "localhost:5006,127.0.0.1:5006"
      TRANSZONE_NUM_PROCS: "1"
      TRANSZONE_NUM_THREADS: "4"
      TRANSZONE_SCHEDULER: tcp://scheduler:8786
    depends_on:
      - scheduler

  scheduler:
    <<: *transzone
    command: ["dask", "scheduler", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "8787:8787"  # Dask's own dashboard
    healthcheck:
      test: ["CMD", "python3", "-c", "import socket; socket.create_connection(('127.0.0.1', 8786), 4)"]
      interval: 30s
      timeout: 5s
      start_period: 20s

  worker:
    <<: *transzone
    # one single-threaded worker process per container: the numba kernels of a case
    # use one core (NUMBA_NUM_THREADS); add replicas, not threads, for more cores
    command: ["dask", "worker", "tcp://scheduler:8786", "--nworkers", "1", "--nthreads", "1", "--memory-limit", "3GiB"]
    environment:
      <<: *environment
      NUMBA_NUM_THREADS: "1"
    deploy:
      replicas: 2
    healthcheck:
      disable: true
    depends_on:
      - scheduler

volumes:
  cache:
