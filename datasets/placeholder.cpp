namespace leapscope {}
