// web-ifc's side of the comparison: OpenModel + StreamAllMeshes (its own
// benchmark's calls), copying each mesh's vertex and index data out as a viewer
// would; prints JSON figures.
const fs = require("fs");
const WebIFC = require("web-ifc");
(async () => {
  const api = new WebIFC.IfcAPI();
  await api.Init();
  const t0 = performance.now();
  const data = fs.readFileSync(process.argv[2]);
  const model = api.OpenModel(new Uint8Array(data), { COORDINATE_TO_ORIGIN: true });
  const t1 = performance.now();
  let meshes = 0, triangles = 0;
  api.StreamAllMeshes(model, (mesh) => {
    meshes++;
    const geoms = mesh.geometries;
    for (let i = 0; i < geoms.size(); i++) {
      const g = api.GetGeometry(model, geoms.get(i).geometryExpressID);
      const v = api.GetVertexArray(g.GetVertexData(), g.GetVertexDataSize());
      const ix = api.GetIndexArray(g.GetIndexData(), g.GetIndexDataSize());
      triangles += ix.length / 3;
      if (v.length === 0) triangles += 0;
      g.delete();
    }
  });
  const t2 = performance.now();
  api.CloseModel(model);
  console.log(JSON.stringify({ parse_ms: t1 - t0, geometry_ms: t2 - t1, total_ms: t2 - t0,
    meshes, triangles, peak_rss_mb: process.resourceUsage().maxRSS / 1e3 }));
})();
