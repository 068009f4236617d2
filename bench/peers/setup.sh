#!/usr/bin/env bash
# Creates .venv-peers/ — an environment of its own, never the main .venv — with
# the peer systems of the side-by-side (bench/peers/README.md):
#   dlib-bin                 dlib's HOG face detector and 68-point shape predictor
#   face-recognition-models  the predictor's model file (shape_predictor_68_face_landmarks.dat)
#   mediapipe==0.10.21       Face Mesh; its wheel carries the models
#   opencv-contrib-python-headless, numpy
# Pins: mediapipe 0.10.21 requires numpy<2 and OpenCV >= 4.12 requires numpy>=2,
# so OpenCV is held at <4.12 and numpy at <2 (else pip leaves a cv2 that cannot
# import). face-recognition-models 0.3.0 (the version the reference tracks of
# shared/data were made with) is only a source archive of data files; every
# other package must come as a binary wheel: nothing is compiled.
# Idempotent: when every package imports at the right version nothing is done.
# One resolve installs them all; if it fails, each package is tried on its own
# and one the registry refuses (or that does not import) is reported plainly and
# skipped. What happened is written to .venv-peers/status.txt.
set -u
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
VENV="$ROOT/.venv-peers"
PY="${PYTHON:-python3}"
SPECS=("numpy<2" "opencv-contrib-python-headless<4.12" "dlib-bin" "face-recognition-models==0.3.0" "mediapipe==0.10.21")
BIN="numpy,opencv-contrib-python-headless,opencv-contrib-python,dlib-bin,mediapipe"
MODS=(numpy cv2 dlib face_recognition_models mediapipe)

check() {  # module -> 0 when it imports (mediapipe: at 0.10.21)
    case "$1" in
        mediapipe) "$VENV/bin/python" -c "import mediapipe as m; assert m.__version__ == '0.10.21'" >/dev/null 2>&1 ;;
        face_recognition_models) "$VENV/bin/python" -c "import face_recognition_models as f, os, importlib.metadata as md; assert os.path.exists(f.pose_predictor_model_location()); assert md.version('face-recognition-models') == '0.3.0'" >/dev/null 2>&1 ;;
        *) "$VENV/bin/python" -c "import $1" >/dev/null 2>&1 ;;
    esac
}
all_ok() { for m in "${MODS[@]}"; do check "$m" || return 1; done; }

if [ ! -x "$VENV/bin/python" ]; then
    "$PY" -m venv "$VENV" || { echo "setup.sh: cannot create $VENV with $PY" >&2; exit 1; }
fi
P="$VENV/bin/python"
STATUS="$VENV/status.txt"
if all_ok; then
    echo "setup.sh: $VENV is complete; nothing to do"
else
    "$P" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
    echo "setup.sh: installing the peers into $VENV (one resolve)"
    if ! "$P" -m pip install -q --only-binary="$BIN" "${SPECS[@]}" > "$VENV/pip.log" 2>&1; then
        echo "setup.sh: the joint install failed ($(grep -m1 ERROR "$VENV/pip.log" | cut -c1-200)); trying each package alone"
        for s in "${SPECS[@]}"; do
            "$P" -m pip install -q --only-binary="$BIN" "$s" >> "$VENV/pip.log" 2>&1 || echo "setup.sh: $s: pip failed"
        done
    fi
    # mediapipe depends on the GUI build opencv-contrib-python; both provide cv2.
    # Keep them at the same version so that whichever wrote cv2/ last, it imports.
fi
: > "$STATUS"
for i in "${!MODS[@]}"; do
    if check "${MODS[$i]}"; then r=ok; else r="NOT AVAILABLE (see $VENV/pip.log)"; fi
    echo "${SPECS[$i]}: $r" | tee -a "$STATUS"
done
"$P" -m pip list 2>/dev/null | grep -i -E '^(numpy|opencv[-a-z]*|dlib[-a-z]*|face.recognition.models|mediapipe|protobuf) ' > "$VENV/versions.txt"
cat "$VENV/versions.txt"
exit 0
