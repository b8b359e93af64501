"""The faster-whisper side of `cobuild voice bench`: the same clips, the same
weights (the CTranslate2 directory the ggml model was converted from), greedy,
English, no VAD, no timestamps, the same thread count. Prints one JSON line
per clip: {"file", "seconds": [per run], "text"}.

usage: python bench_faster_whisper.py CT2_DIR THREADS RUNS CLIP.wav...
"""
import json
import sys
import time
import wave

import numpy as np
from faster_whisper import WhisperModel


def read(path):
    with wave.open(path) as w:
        assert w.getframerate() == 16000 and w.getnchannels() == 1 and w.getsampwidth() == 2
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16)
    return pcm.astype(np.float32) / 32768.0


def main():
    ct2_dir, threads, runs, clips = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
    model = WhisperModel(ct2_dir, device="cpu", compute_type="default", cpu_threads=threads, num_workers=1)
    opts = dict(beam_size=1, language="en", without_timestamps=True, vad_filter=False,
                condition_on_previous_text=False, temperature=0.0)
    # Warm-up, as the app's recognizer does at load.
    list(model.transcribe(np.zeros(16000, dtype=np.float32), **opts)[0])
    for path in clips:
        audio = read(path)
        times, text = [], ""
        for _ in range(runs):
            t = time.perf_counter()
            segments, _info = model.transcribe(audio, **opts)
            text = "".join(s.text for s in segments).strip()
            times.append(time.perf_counter() - t)
        print(json.dumps({"file": path, "seconds": times, "text": text}), flush=True)


if __name__ == "__main__":
    main()
