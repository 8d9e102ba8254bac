#pragma once
// Small fixed-size vector and symmetric-tensor types used by the physics kernels.
// Plain aggregates so that particle fields stay trivially copyable for MPI and HDF5.
#include <cmath>

namespace ddem {

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr double& operator[](int k) { return k == 0 ? x : (k == 1 ? y : z); }
  constexpr double operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
  constexpr Vec3& operator+=(const Vec3& b) {
    x += b.x;
    y += b.y;
    z += b.z;
    return *this;
  }
  constexpr Vec3& operator-=(const Vec3& b) {
    x -= b.x;
    y -= b.y;
    z -= b.z;
    return *this;
  }
  constexpr Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  friend constexpr bool operator==(const Vec3&, const Vec3&) = default;
};

constexpr Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
constexpr Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
constexpr Vec3 operator*(double s, Vec3 a) { return a *= s; }
constexpr Vec3 operator*(Vec3 a, double s) { return a *= s; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double norm2(const Vec3& a) { return dot(a, a); }
inline double norm(const Vec3& a) { return std::sqrt(norm2(a)); }

/// Symmetric 3x3 tensor in Voigt order (xx, yy, zz, xy, yz, xz) with tensor (not engineering)
/// shear components, as in the paper's Eq. 25.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, yz = 0, xz = 0;

  constexpr Sym3& operator+=(const Sym3& b) {
    xx += b.xx;
    yy += b.yy;
    zz += b.zz;
    xy += b.xy;
    yz += b.yz;
    xz += b.xz;
    return *this;
  }
  constexpr Sym3& operator-=(const Sym3& b) {
    xx -= b.xx;
    yy -= b.yy;
    zz -= b.zz;
    xy -= b.xy;
    yz -= b.yz;
    xz -= b.xz;
    return *this;
  }
  constexpr Sym3& operator*=(double s) {
    xx *= s;
    yy *= s;
    zz *= s;
    xy *= s;
    yz *= s;
    xz *= s;
    return *this;
  }
  friend constexpr bool operator==(const Sym3&, const Sym3&) = default;
};

constexpr Sym3 operator*(double s, Sym3 a) { return a *= s; }
constexpr Sym3 operator+(Sym3 a, const Sym3& b) { return a += b; }
constexpr Sym3 operator-(Sym3 a, const Sym3& b) { return a -= b; }

/// a.T.a: the normal component of the tensor along the unit vector a.
constexpr double normal_component(const Sym3& t, const Vec3& a) {
  return t.xx * a.x * a.x + t.yy * a.y * a.y + t.zz * a.z * a.z +
         2.0 * (t.xy * a.x * a.y + t.yz * a.y * a.z + t.xz * a.x * a.z);
}

/// Symmetric part of the outer product a (x) b.
constexpr Sym3 sym_outer(const Vec3& a, const Vec3& b) {
  return {a.x * b.x,
          a.y * b.y,
          a.z * b.z,
          0.5 * (a.x * b.y + a.y * b.x),
          0.5 * (a.y * b.z + a.z * b.y),
          0.5 * (a.x * b.z + a.z * b.x)};
}

/// Double contraction t:u of two symmetric tensors.
constexpr double ddot(const Sym3& t, const Sym3& u) {
  return t.xx * u.xx + t.yy * u.yy + t.zz * u.zz + 2.0 * (t.xy * u.xy + t.yz * u.yz + t.xz * u.xz);
}

/// Frobenius norm, an upper bound of |a.T.a| for every unit vector a.
inline double frobenius(const Sym3& t) { return std::sqrt(ddot(t, t)); }

}  // namespace ddem
