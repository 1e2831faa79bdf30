// Exception hierarchy of bodyshape (house style: PMP's InvalidInputException / IOException).
//
// Broken input and failed I/O throw; non-convergence of an optimiser is never an exception but a
// status in the corresponding Result struct. Messages name the file (and line, vertex or field)
// and the problem, so the CLI can print one clear line.
#pragma once

#include <stdexcept>
#include <string>

namespace bodyshape {

/// Base class of every exception thrown by bodyshape.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Input that is malformed or violates a precondition (wrong sizes, NaN, bad options).
class InvalidInput : public Error {
 public:
  using Error::Error;
};

/// A file that cannot be read or written, or whose contents are malformed.
/// what() is "<path>: <problem>" (with ":<line>" after the path when a line is known).
class IOError : public Error {
 public:
  IOError(const std::string& path, const std::string& problem)
      : Error(path + ": " + problem), path_(path) {}
  IOError(const std::string& path, long line, const std::string& problem)
      : Error(path + ":" + std::to_string(line) + ": " + problem), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace bodyshape
