# gearviz dashboard.
#   Build: docker build -t gearviz .
#   Run:   docker run --rm -p 5006:5006 gearviz                       → http://localhost:5006/app
#          docker run --rm -p 8080:5006 -e GEARVIZ_ALLOW_ORIGIN=lab.example.org,localhost:8080 gearviz
# GEARVIZ_ALLOW_ORIGIN: comma-separated host[:port] list of the browser origins allowed to open the websocket
# (what the user types in the address bar); default localhost:5006. The container listens on 0.0.0.0:5006;
# GET /liveness answers 200 while the server is up (used by the HEALTHCHECK).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    OPENBLAS_NUM_THREADS=1 \
    GEARVIZ_ALLOW_ORIGIN=localhost:5006

RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin gearviz
WORKDIR /app

# dependencies first (cached while only the app changes), then the package itself
COPY pyproject.toml README.md ./
COPY gearviz ./gearviz
RUN pip install . && rm -rf /root/.cache

COPY app.py ./
COPY assets ./assets
RUN chown -R gearviz:gearviz /app
USER gearviz

EXPOSE 5006
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD python -c "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:5006/liveness', timeout=4).status != 200)"

# sh expands the allow-list into one --allow-websocket-origin per entry; exec hands PID 1 to panel (signals)
CMD ["sh", "-c", "set -- ; for o in $(echo \"$GEARVIZ_ALLOW_ORIGIN\" | tr ',' ' '); do set -- \"$@\" --allow-websocket-origin \"$o\"; done; exec panel serve app.py --address 0.0.0.0 --port 5006 --liveness --num-procs ${GEARVIZ_PROCS:-2} --setup gearviz/ui/warm.py \"$@\""]
