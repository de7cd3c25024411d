// The parts of three.js the viewer uses, bundled by tools/web/build_three.sh into
// assets/web/three.bundle.min.js (one IIFE, global `THREE`), so a page needs no network.
export {
  AmbientLight, AxesHelper, BufferAttribute, BufferGeometry, Color, DirectionalLight,
  DoubleSide, Float32BufferAttribute, GridHelper, Group, InstancedMesh, Line,
  LineBasicMaterial, LineSegments, Matrix4, Mesh, MeshBasicMaterial, MeshLambertMaterial,
  MeshStandardMaterial, Object3D, PerspectiveCamera, Quaternion, Raycaster, Scene,
  SphereGeometry, Vector2, Vector3, WebGLRenderer, EdgesGeometry, REVISION, Points,
  PointsMaterial,
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
