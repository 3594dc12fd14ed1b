# gearviz dashboard. Build: docker build -t gearviz .   Run: docker run -p 5006:5006 gearviz
# GEARVIZ_ALLOW_ORIGIN: comma-separated websocket origins allowed (host[:port]); default localhost:5006.
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 GEARVIZ_ALLOW_ORIGIN=localhost:5006
RUN useradd --create-home --uid 1000 gearviz
WORKDIR /app
COPY pyproject.toml README.md ./
COPY gearviz ./gearviz
RUN pip install --no-cache-dir .
COPY app.py ./
COPY assets ./assets
USER gearviz
EXPOSE 5006
HEALTHCHECK --interval=30s --timeout=5s CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:5006/liveness')"
CMD ["sh", "-c", "origins=''; for o in $(echo \"$GEARVIZ_ALLOW_ORIGIN\" | tr ',' ' '); do origins=\"$origins --allow-websocket-origin $o\"; done; exec panel serve app.py --address 0.0.0.0 --port 5006 --liveness --num-procs 1 $origins"]
