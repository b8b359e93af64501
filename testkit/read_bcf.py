"""Reads a BCF file with bcf-client (IfcOpenShell's BCF library, PyPI
`bcf-client`) and prints what it found as JSON: the version, the project,
and per topic its markup, comments and viewpoints (the selected components'
IfcGuids, the camera, the snapshot's size and SHA-256).

    python read_bcf.py FILE.bcf
"""

import hashlib
import json
import sys
from pathlib import Path

from bcf import bcfxml

with bcfxml.load(Path(sys.argv[1])) as bcf:
    topics = []
    for guid, handler in bcf.topics.items():
        t = handler.topic
        views = []
        for name, vp in handler.viewpoints.items():
            cam = vp.visualization_info.perspective_camera
            p = lambda v: [v.x, v.y, v.z]
            views.append({
                "file": name,
                "selected": list(vp.get_selected_guids() or []),
                "camera": None if cam is None else {
                    "position": p(cam.camera_view_point), "direction": p(cam.camera_direction),
                    "up": p(cam.camera_up_vector), "fov": cam.field_of_view},
                "snapshot_bytes": len(vp.snapshot) if vp.snapshot else 0,
                "snapshot_sha256": hashlib.sha256(vp.snapshot).hexdigest() if vp.snapshot else None,
            })
        topics.append({
            "guid": guid, "title": t.title, "description": t.description,
            "type": t.topic_type, "status": t.topic_status, "labels": list(t.labels or []),
            "author": t.creation_author,
            "comments": [c.comment for c in handler.comments],
            "viewpoints": views,
            "header_files": [f.filename for f in (handler.header.file if handler.header else [])],
        })
    project = bcf.project
    print(json.dumps({"version": bcf.version.version_id, "project": project.name if project else None,
                      "topics": topics}))
