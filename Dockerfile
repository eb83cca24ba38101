# One image for every pigi service; docker-compose.yml picks the process per container.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    HF_HUB_OFFLINE=1

# pybullet and OMPL wheels need a C++ runtime and OpenGL libraries for rendering.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libgomp1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY shared ./shared
COPY services ./services
# CPU torch first (the default index would pull CUDA wheels); then the project.
RUN pip install --index-url https://download.pytorch.org/whl/cpu "torch==2.13.0" \
    && pip install .

RUN useradd --create-home pigi && mkdir -p /app/models && chown pigi /app/models
USER pigi

EXPOSE 8002 8003 8004
CMD ["python", "-m", "services.stack", "planner", "--host", "0.0.0.0", "--port", "8002"]
