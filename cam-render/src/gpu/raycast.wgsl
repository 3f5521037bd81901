// The CPU backend's ray caster, one invocation per pixel of every camera of a batch.
// Output: an atlas buffer, camera-major (camera, row, column), colour packed as
// r | g << 8 | b << 16 | mask << 24, and depth along the optical axis.

struct Params {
    width: u32,
    height: u32,
    n_cams: u32,
    tex_n: u32,
    focal: f32,
    near: f32,
    far: f32,
    tex_period: f32,
    tex_levels: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
};

struct Cam {
    pos: vec4<f32>,    // xyz: centre; w: ground shading factor
    r0: vec4<f32>,     // camera x axis in world; w: ambient
    r1: vec4<f32>,     // camera y axis; w: diffuse intensity
    r2: vec4<f32>,     // camera z axis
    light: vec4<f32>,  // normalised direction towards the light
    sky_h: vec4<f32>,
    sky_z: vec4<f32>,
    prims: vec4<u32>,  // x: first primitive, y: count
};

struct Prim {
    info: vec4<u32>,   // x: kind (0 sphere, 1 capsule, 2 box), y: packed colour, z: target
    a: vec4<f32>,
    b: vec4<f32>,
    c: vec4<f32>,
    d: vec4<f32>,
    e: vec4<f32>,
};

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> cams: array<Cam>;
@group(0) @binding(2) var<storage, read> prims: array<Prim>;
@group(0) @binding(3) var<storage, read> tex: array<u32>;
@group(0) @binding(4) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(5) var<storage, read_write> out_depth: array<f32>;

const MISS: vec4<f32> = vec4<f32>(-1.0, 0.0, 0.0, 0.0);

fn sphere(o: vec3<f32>, d: vec3<f32>, c: vec3<f32>, r: f32, tmin: f32, tmax: f32) -> vec4<f32> {
    let oc = o - c;
    let a = dot(d, d);
    let b = dot(oc, d);
    let cc = dot(oc, oc) - r * r;
    let disc = b * b - a * cc;
    if (disc < 0.0) { return MISS; }
    let t = (-b - sqrt(disc)) / a;
    if (t <= tmin || t >= tmax) { return MISS; }
    return vec4<f32>(t, (oc + d * t) / r);
}

fn capsule(o: vec3<f32>, d: vec3<f32>, pa: vec3<f32>, pb: vec3<f32>, r: f32, tmin: f32, tmax: f32) -> vec4<f32> {
    let ba = pb - pa;
    let oa = o - pa;
    let baba = dot(ba, ba);
    let bard = dot(ba, d);
    let baoa = dot(ba, oa);
    let rdoa = dot(d, oa);
    let oaoa = dot(oa, oa);
    let dd = dot(d, d);
    let qa = baba * dd - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oaoa - baoa * baoa - r * r * baba;
    let h = qb * qb - qa * qc;
    if (h < 0.0) { return MISS; }
    var y: f32;
    if (qa > 1e-12 * baba * dd) {
        let t = (-qb - sqrt(h)) / qa;
        y = baoa + t * bard;
        if (y > 0.0 && y < baba) {
            if (t <= tmin || t >= tmax) { return MISS; }
            let p = oa + d * t;
            return vec4<f32>(t, (p - ba * (y / baba)) / r);
        }
    } else {
        if (bard > 0.0) { y = -1.0; } else { y = baba + 1.0; }
    }
    var c = pb;
    if (y <= 0.0) { c = pa; }
    return sphere(o, d, c, r, tmin, tmax);
}

fn cuboid(o: vec3<f32>, d: vec3<f32>, center: vec3<f32>, half: vec3<f32>,
          c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>, tmin: f32, tmax: f32) -> vec4<f32> {
    // Local frame: the rotation's transpose applied to the ray.
    let rel = o - center;
    let lo = vec3<f32>(dot(c0, rel), dot(c1, rel), dot(c2, rel));
    let ld = vec3<f32>(dot(c0, d), dot(c1, d), dot(c2, d));
    let inv = 1.0 / ld;
    let t1 = (-half - lo) * inv;
    let t2 = (half - lo) * inv;
    let tn = min(t1, t2);
    let tf = max(t1, t2);
    let t_near = max(max(tn.x, tn.y), tn.z);
    let t_far = min(min(tf.x, tf.y), tf.z);
    if (t_near > t_far || t_near <= tmin || t_near >= tmax) { return MISS; }
    var nl: vec3<f32>;
    if (tn.x >= tn.y && tn.x >= tn.z) {
        nl = vec3<f32>(-sign(ld.x), 0.0, 0.0);
    } else if (tn.y >= tn.z) {
        nl = vec3<f32>(0.0, -sign(ld.y), 0.0);
    } else {
        nl = vec3<f32>(0.0, 0.0, -sign(ld.z));
    }
    return vec4<f32>(t_near, c0 * nl.x + c1 * nl.y + c2 * nl.z);
}

fn unpack(c: u32) -> vec3<f32> {
    return vec3<f32>(f32(c & 255u), f32((c >> 8u) & 255u), f32((c >> 16u) & 255u));
}

fn level_offset(l: u32) -> u32 {
    var off = 0u;
    var n = P.tex_n;
    for (var k = 0u; k < l; k = k + 1u) {
        off = off + n * n;
        n = n >> 1u;
    }
    return off;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let j = gid.y;
    let ci = gid.z;
    if (i >= P.width || j >= P.height || ci >= P.n_cams) { return; }
    let cam = cams[ci];
    let o = cam.pos.xyz;
    let cx = 0.5 * f32(P.width);
    let cy = 0.5 * f32(P.height);
    let base = cam.r1.xyz * ((f32(j) + 0.5 - cy) / P.focal) + cam.r2.xyz;
    let d = base + cam.r0.xyz * ((f32(i) + 0.5 - cx) / P.focal);
    // Mip level of the row, from its centre column (as the CPU backend).
    let dc = base + cam.r0.xyz * ((f32(P.width / 2u) + 0.5 - cx) / P.focal);
    var level = 0u;
    if (o.z > 0.0 && dc.z < 0.0) {
        let tc = -o.z / dc.z;
        let len = length(dc);
        let grazing = max(-dc.z / len, 0.05);
        let ratio = tc * len / P.focal / sqrt(grazing) / (P.tex_period / f32(P.tex_n));
        if (ratio > 1.0) {
            level = min(u32(floor(log2(ratio))), P.tex_levels - 1u);
        }
    }
    var color: vec3<f32>;
    var depth = P.far;
    var mask = 0u;
    let t = -o.z / d.z;
    if (o.z > 0.0 && t > 0.0 && t < P.far) {
        let n = P.tex_n >> level;
        let s = f32(n) / P.tex_period;
        let ti = u32(i32(floor((o.x + t * d.x) * s)) & i32(n - 1u));
        let tj = u32(i32(floor((o.y + t * d.y) * s)) & i32(n - 1u));
        let texel = unpack(tex[level_offset(level) + tj * n + ti]);
        color = floor(min(texel * cam.pos.w, vec3<f32>(255.0)));
        depth = t;
    } else {
        let e = clamp(d.z / length(d), 0.0, 1.0);
        color = floor(cam.sky_h.xyz + (cam.sky_z.xyz - cam.sky_h.xyz) * e);
    }
    let first = cam.prims.x;
    let count = cam.prims.y;
    for (var k = 0u; k < count; k = k + 1u) {
        let p = prims[first + k];
        var hit: vec4<f32>;
        if (p.info.x == 0u) {
            hit = sphere(o, d, p.a.xyz, p.a.w, P.near, depth);
        } else if (p.info.x == 1u) {
            hit = capsule(o, d, p.a.xyz, p.b.xyz, p.a.w, P.near, depth);
        } else {
            hit = cuboid(o, d, p.a.xyz, p.b.xyz, p.c.xyz, p.d.xyz, p.e.xyz, P.near, depth);
        }
        if (hit.x > 0.0) {
            let shade = cam.r0.w + cam.r1.w * max(dot(hit.yzw, cam.light.xyz), 0.0);
            color = floor(min(unpack(p.info.y) * shade, vec3<f32>(255.0)));
            depth = hit.x;
            mask = p.info.z;
        }
    }
    let idx = (ci * P.height + j) * P.width + i;
    let rgb = vec3<u32>(color);
    out_color[idx] = rgb.x | (rgb.y << 8u) | (rgb.z << 16u) | (mask << 24u);
    out_depth[idx] = depth;
}
