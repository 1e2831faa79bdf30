#include "bodyshape/io/build_info.h"

#include <cholmod.h>
#include <csv.h>
#include <curl/curl.h>
#include <embree3/rtcore_config.h>
#include <meshoptimizer.h>
#include <omp.h>
#include <openssl/crypto.h>
#include <openvdb/version.h>
#include <zip.h>

#include <Eigen/Core>
#include <boost/version.hpp>
#include <nanoflann.hpp>
#include <nlohmann/json.hpp>

namespace bodyshape {

namespace {

std::string dotted(long major, long minor, long patch) {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch);
}

}  // namespace

std::vector<LibraryVersion> library_versions() {
  const curl_version_info_data* curl = curl_version_info(CURLVERSION_NOW);
  std::string boost = BOOST_LIB_VERSION;
  for (char& c : boost)
    if (c == '_') c = '.';
  return {
      {"Eigen", dotted(EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION),
       "linear algebra, sparse solvers"},
      {"nlohmann_json",
       dotted(NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR,
              NLOHMANN_JSON_VERSION_PATCH),
       "JSON files"},
      {"nanoflann",
       dotted(NANOFLANN_VERSION >> 8, (NANOFLANN_VERSION >> 4) & 0xf, NANOFLANN_VERSION & 0xf),
       "k-d trees for nearest neighbours"},
      {"Embree", RTC_VERSION_STRING, "ray casting of the virtual scanner"},
      {"OpenVDB", OPENVDB_LIBRARY_VERSION_STRING, "TSDF volume and mesh extraction of the scanner"},
      {"meshoptimizer",
       dotted(MESHOPTIMIZER_VERSION / 1000, MESHOPTIMIZER_VERSION / 10 % 100,
              MESHOPTIMIZER_VERSION % 10),
       "decimation of scans"},
      {"CHOLMOD", dotted(CHOLMOD_MAIN_VERSION, CHOLMOD_SUB_VERSION, CHOLMOD_SUBSUB_VERSION),
       "supernodal sparse Cholesky (SuiteSparse)"},
      {"libcurl", curl && curl->version ? curl->version : LIBCURL_VERSION, "asset download"},
      {"OpenSSL", OpenSSL_version(OPENSSL_VERSION_STRING), "SHA-256 of the assets"},
      {"libzip", zip_libzip_version(), "model files (.npz)"},
      {"libcsv", dotted(CSV_MAJOR, CSV_MINOR, CSV_RELEASE), "CSV tables of the reports"},
      {"Boost.Math", boost, "chi-square quantile of the shape bound"},
      {"OpenMP", std::to_string(_OPENMP),
       "parallel loops, " + std::to_string(omp_get_max_threads()) + " threads"},
      {"LBFGSpp", "unversioned", "L-BFGS optimisation; its headers carry no version"},
      {"stb", "unversioned", "PNG files and the text of renders; its headers carry no version"},
  };
}

std::string compiler_version() {
#if defined(__clang__)
  std::string c = "Clang " __clang_version__;
#elif defined(__GNUC__)
  std::string c = "GCC " + dotted(__GNUC__, __GNUC_MINOR__, __GNUC_PATCHLEVEL__);
#else
  std::string c = "unknown compiler";
#endif
  return c + ", C++" + std::to_string(__cplusplus / 100 % 100);
}

}  // namespace bodyshape
