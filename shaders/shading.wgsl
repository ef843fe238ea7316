// Local illumination from the gradient (headlight).

//#import spline
//#import raycast

// Local illumination (raycast.rs `light`), off unless the scene has `[render.shading]`:
// mp.shade = (ambient, diffuse, specular, shininess).
override SHADING: bool = false;

// raycast.rs `light`: (factor on the colour, specular term) for the world-space gradient `grad`
// seen along the unit direction `d` (headlight, two-sided; a zero gradient faces the light).
fn light_of(grad: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let g2 = dot(grad, grad);
    var c = 1.0;
    if g2 > 0.0 && g2 < 3.4e38 {
        c = min(abs(dot(grad, d)) * inverseSqrt(g2), 1.0);
    }
    return vec2<f32>(mp.ambient + mp.diffuse * c, mp.specular * pow(c, mp.shininess));
}

// raycast.rs `world_gradient`: J^-T g (zero where J is singular).
fn world_gradient(j: mat3x3<f32>, g: vec3<f32>) -> vec3<f32> {
    let jt = transpose(j);
    let det = determinant(jt);
    if det == 0.0 {
        return vec3<f32>(0.0);
    }
    return inverse3(jt, det) * g;
}
